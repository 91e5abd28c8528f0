"""Design the LMI tracking feedback of each joint for a plan (paper Section V, discrete
time at the 17 ms CAN period) and simulate the throw on PowerCube-like joints with
friction and encoder noise; print the gains, errors and the landing error.

Run:  python examples/05_design_and_simulate_tracking.py
"""

import throwplan as tp


def main() -> None:
    plan = tp.plan_throw("powercube6", tp.PAPER_TARGET_M)
    design = tp.design_tracking(plan, kind="discrete", period_s=0.017)
    disturbed = tp.SimulationOptions(initial_error_rad=(0.005,) * 6,
                                     coulomb_rad_s2=0.2, viscous_1_s=0.5, noise_rad=1e-4)
    result = tp.simulate_tracking(plan, design, disturbed)
    limits = plan.robot.acceleration_command_limit_rad_s2
    print(" joint  K = [k1, k2]          contraction/period  |e| after 0.1 s [mrad]  "
          "peak command / limit [rad/s^2]")
    for j, joint in enumerate(design.joints):
        print(f"   {j + 1}    [{joint.gain[0]:7.2f}, {joint.gain[1]:6.2f}]   {joint.rate:10.3f}"
              f"          {1000 * result.worst_after_rad[j]:10.3f}            "
              f"{result.peak_command_rad_s2[j]:6.2f} / {limits[j]:.1f}")
    print(f"landing error after tracking: {1000 * result.landing_error_m:.2f} mm (release "
          f"at t = {result.release_t_s:.4f} s, planned {plan.release.t_s:.4f} s)")


if __name__ == "__main__":
    main()
