default:
  gamma: 0.99
