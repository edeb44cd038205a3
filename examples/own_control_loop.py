"""Your own control loop: call the controller step by step against the simulation plant.

Shows what ``simulate`` does for you, written out: every 1 ms control period, read the encoders
(``plant.measure``), compute the motor torques (``controller.step(t, q_a, qd_a)``: the estimator
closes the loop, sigma blends the general and simplified models), saturate and apply them for
one period (``plant.step``). The robot follows the paper's five-bar trajectory (two crossings of
the Type-2 singularity, 0.8 s) under the multi-model law (24); the loop counts the assembly-mode
changes of the true robot. Replace the plant calls by your robot's I/O. Takes about 10 s.
Run: ``python examples/own_control_loop.py``
"""

import numpy as np

import parallel_ctc as pc

robot = pc.load_robot("fivebar")
data = robot.create_data()
js = pc.paper_trajectory(robot).sample(np.arange(0.0, 0.8 + 1e-9, 1e-3))
controller = pc.make_controller("multi_model", robot, pc.Reference.from_joint_trajectory(js),
                             pc.ControllerConfig.critically_damped(robot.n, omega=40.0))
plant = pc.PlantConfig().make_plant(robot, q0=js.q[0])   # the true robot (perturbed model)
controller.reset(js.q[0])

modes, max_error, period = [pc.assembly_mode(robot, data, plant.q)], 0.0, plant.config.control_period
for k, t in enumerate(js.time):
    q_a, qd_a = plant.measure()                  # encoders
    tau = controller.step(t, q_a, qd_a)          # torques for this period (N m)
    tau_applied, saturated = plant.saturate(tau)
    max_error = max(max_error, float(np.abs(q_a - js.q_a[k]).max()))
    if k < len(js.time) - 1:
        plant.step(tau_applied)                  # one period, torques held (zero-order hold)
    mode = pc.assembly_mode(robot, data, plant.q)
    if mode != 0 and mode != modes[-1]:
        modes.append(mode)

last = controller.last                           # what the controller saw in its last step
print(f"periods={len(js.time)} ({period * 1e3:.0f} ms) assembly_modes={modes} crossed={modes == [-1, 1, -1]}")
print(f"max tracking error {np.degrees(max_error):.3f} deg; last sigma={last.get('sigma', 0.0):.2f}")
