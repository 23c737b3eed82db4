"""Export of a trained policy for a robot controller (`evaluate.py RUN_DIR --export DIR`).

`export.py` writes the files `swingmaze_controller.load` reads: a Q-table or planner as JSON,
a network as ONNX.
"""
