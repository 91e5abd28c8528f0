"""Evaluate the paper's reported optimum h under the default robot and print every margin.

Section VI.A of the paper reports h = [0.493, -0.465, 0.858, 0.583, -1.098, 0.586, 0.920,
0.391] for the target [1, 1, -1] m. Margins are normalised and signed: >= 0 satisfied.

Run:  python examples/06_paper_optimum_under_this_model.py
"""

import numpy as np

from throwplan import H_NAMES, ThrowModelOptions, ThrowProblem, load_robot

PAPER_H = np.array([0.493, -0.465, 0.858, 0.583, -1.098, 0.586, 0.920, 0.391])
TARGET_M = np.array([1.0, 1.0, -1.0])


def main() -> None:
    robot = load_robot("powercube6")
    # No headroom kept for the feedback: constraint (5) as close to the paper's as eq. (11)
    # allows (its 10.4 rad/s^2 against Table II's 10.402).
    paper = ThrowModelOptions(feedback_headroom=0.0)
    evaluation = ThrowProblem(robot, TARGET_M, options=paper).evaluate(PAPER_H)
    print("h:", ", ".join(f"{n}={v:.3f}" for n, v in zip(H_NAMES, PAPER_H)))
    print(f"status: {evaluation.status_names[0]}, IK solutions within limits: "
          f"{evaluation.n_valid_ik[0]}, feasible: {bool(evaluation.feasible[0])}")
    print(f"release point [m]: {np.round(evaluation.ball_position_m[0], 4).tolist()}, "
          f"speed {np.linalg.norm(evaluation.ball_velocity_m_s[0]):.3f} m/s")
    print(f"q_r [deg]:   {np.round(np.degrees(evaluation.q_release_rad[0]), 2).tolist()}")
    print(f"qd_r [deg/s]: {np.round(np.degrees(evaluation.qd_release_rad_s[0]), 1).tolist()}")
    print(f"objective J = {evaluation.objective[0]:.3f} (time {evaluation.objective_time[0]:.3f}, "
          f"deceleration {evaluation.objective_deceleration[0]:.3f}, "
          f"jerk {evaluation.objective_jerk[0]:.3f})")
    print("margins (>= 0 satisfied), per joint 1..6 or per supply:")
    for name, values in evaluation.margins.items():
        print(f"  {name:15s} {np.round(np.atleast_1d(values[0]), 3).tolist()}")
    print("currents [A]          motors 1..6                              supplies")
    print(f"  quick (h_a only)    {np.round(evaluation.quick_motor_current_a[0], 2).tolist()}  "
          f"{np.round(evaluation.quick_supply_current_a[0], 2).tolist()}")
    print(f"  whole motion        {np.round(evaluation.peak_motor_current_a[0], 2).tolist()}  "
          f"{np.round(evaluation.peak_supply_current_a[0], 2).tolist()}")
    print(f"  limits              {robot.motor_current_limit_a.tolist()}  "
          f"{robot.supply_current_limit_a.tolist()}")


if __name__ == "__main__":
    main()
