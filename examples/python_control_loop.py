"""The paper's Case 1 closed loop built in python-control from ptauv's pieces, checked against
ptauv's own sampled run.

The plant (actuators + vehicle, zero-order hold over the 20 ms control period, RK4 steps of
1 ms inside), the discrete controller (PT sliding mode + Levant observer) and the reference are
three ``control.NonlinearIOSystem`` objects with named signals; ``control.interconnect`` closes
the loop by name and ``control.input_output_response`` simulates it.

Run:  python examples/python_control_loop.py      (needs pip install 'ptauv[control]')
"""

from __future__ import annotations

import time

import control
import numpy as np

import ptauv
from ptauv.control import LevantObserver
from ptauv.interop.python_control import closed_loop_system

scn = ptauv.Scenario(observer=LevantObserver())  # Case 1 with an implementable observer
cfg = ptauv.SimConfig(t_final=10.0, log_interval=0.02, control_period=0.02)

cl = closed_loop_system(scn, cfg)
print(cl.system)  # subsystems, connections by name, outputs
t0 = time.perf_counter()
res = control.input_output_response(cl.system, cl.timepts, 0, cl.initial_state)
print(f"python-control: {len(cl.timepts) - 1} samples in {time.perf_counter() - t0:.1f} s")

sim = ptauv.simulate(scn, cfg)
eta = res.outputs[:5].T
tau = res.outputs[10:].T
print(f"max |η_python-control − η_ptauv| = {np.abs(eta - sim.eta.values).max():.1e} m or rad")
print(f"max |τ_python-control − τ_ptauv| = {np.abs(tau - sim.tau_c.values).max():.1e} N or N·m")
