"""A closed-loop reach at 100 Hz with a certified cdsp model, logged to Rerun.

Notebook-style: each block below is a cell. It loads the sample model (``scripts/run_sample.sh`` makes it),
moves the goal, and runs a controller loop: every 10 ms it reads the (simulated) hand position, asks the
certified field for the velocity towards the goal and commands it, limited to a top speed. Halfway the goal
moves again and the hand is pushed off its path; contraction brings it back. Everything is logged to a
Rerun recording saved to a file, so it runs headless:

    .venv/bin/python examples/python/closed_loop.py [MODEL.mcap] [--rrd OUT.rrd]   # scripts/run_sample.sh runs it
    .venv/bin/rerun out/python/closed_loop.rrd
"""

# %% Load the model: refused unless its contraction certificate verifies.
import argparse
from pathlib import Path

import numpy as np
import rerun as rr

import cdsp

parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
parser.add_argument("model", nargs="?", default="out/sample/model.mcap")
parser.add_argument("--rrd", default="out/python/closed_loop.rrd")
parser.add_argument("--seconds", type=float, default=6.0)
args = parser.parse_args()

model = cdsp.Model.open(args.model)
report = model.certify()
print(f"{model.family}: certified at rate {report.rate:.3f} 1/s, margin {report.margin:.3e}")
demos = cdsp.read_demos(args.model)

# %% The controller: 100 Hz, velocity commands capped at 1 m/s, a first-order "robot" that follows them.
RATE_HZ = 100.0
DT = 1.0 / RATE_HZ
MAX_SPEED = 1.0
first_goal = model.training_goal + np.array([0.10, -0.05, 0.05])
second_goal = model.training_goal + np.array([-0.05, 0.10, 0.0])
push = np.array([0.0, 0.0, 0.15])  # at half time the hand is shoved up by 15 cm

Path(args.rrd).parent.mkdir(parents=True, exist_ok=True)
rr.init("cdsp_closed_loop")
rr.save(args.rrd)
rr.log("world/demos", rr.LineStrips3D([d.position for d in demos], colors=[150, 150, 150]), static=True)

x = demos[0].position[0].copy()
controller = model.with_goal(first_goal)
trail = [x.copy()]
ticks = int(args.seconds * RATE_HZ)
for tick in range(ticks + 1):
    t = tick * DT
    if tick == ticks // 2:
        controller = model.with_goal(second_goal)
        x = x + push
    command = controller.velocity(x)  # one state: about a microsecond
    speed = np.linalg.norm(command)
    if speed > MAX_SPEED:
        command *= MAX_SPEED / speed
    rr.set_time("time", duration=t)
    rr.log("world/goal", rr.Points3D([controller.goal], radii=0.015, colors=[40, 180, 60]))
    rr.log("world/hand", rr.Points3D([x], radii=0.02, colors=[230, 90, 40]))
    rr.log("world/command", rr.Arrows3D(vectors=[0.2 * command], origins=[x], colors=[230, 90, 40]))
    rr.log("world/trail", rr.LineStrips3D([np.array(trail)], colors=[230, 90, 40]))
    rr.log("control/distance_to_goal", rr.Scalars(float(np.linalg.norm(x - controller.goal))))
    rr.log("control/speed", rr.Scalars(float(min(speed, MAX_SPEED))))
    x = x + DT * command
    trail.append(x.copy())

# %% Where the hand ended, and what the model's own integrator predicts from the same start.
error = np.linalg.norm(x - second_goal)
print(f"after {args.seconds:.1f} s the hand is {1000 * error:.1f} mm from the goal; recording: {args.rrd}")
prediction = model.with_goal(first_goal).rollout(demos[0].position[0], DT, ticks // 2)
rr.log("world/rollout", rr.LineStrips3D([prediction.position], colors=[60, 120, 230]), static=True)
