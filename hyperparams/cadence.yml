# The evaluation cadence (`eval_every`, environment steps between evaluations), decided by the
# world, the same for every learner on it: tabular, planner, dqn, ppo and es curves are sampled
# at the same steps in progress.csv and TensorBoard (issue 37). Not a learner's preset: the
# learners' files (q.yml, dqn.yml, ...) set no cadence but the seed's `study` reproduction.
# Same keys and formulas as those files (agents/runs/presets.py: default, the world's kind, rules on
# its properties). `--eval-freq N` (alias `--eval-every`) or `--hp eval_every=N` override it.
#
# A learner evaluates at the first of its own boundaries (a tabular episode's end, SB3's vector
# step, an es generation) at or after each multiple of eval_every, and once after its first
# boundary; see docs/CADENCE.md.
default:
  eval_every: 1000
# A maze or the compound maze: 1,000 steps per 100 free cells begun (1,000 on the bundled mazes
# up to 100 free cells, 2,000 on random-15x15, 5,000 on perfect-29x29, always a multiple of
# 1,000): an evaluation scores the greedy policy and writes a checkpoint of the whole table, so
# its cost grows with the maze, and the tabular learners (millions of steps a second) would
# spend most of a big maze's run evaluating at a fixed cadence (docs/CADENCE.md measures it).
maze:
  eval_every: =1000 * ceil(free_cells / 100)
compound:
  eval_every: =1000 * ceil(free_cells / 100)
# A maze family is scored on its test mazes (100 by default) at every evaluation.
mazes:
  eval_every: 10000
# The swing's evaluation simulates whole episodes (pymunk): every 3,000 decisions, some 10
# training episodes of the phase observation (the tabular, dqn and ppo presets).
swing:
  eval_every: 3000
