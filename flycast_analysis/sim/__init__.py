"""The bundled rod simulator: link-chain rod, 3-DOF arm, Gaussian cast profiles.

Simulation result convention (``SimResult.to_frame()``, and the Parquet file
``flycast simulate`` writes), one row per integration step, float64:

* ``t`` [s], from the cast start (t = 0).
* ``theta_1`` ... ``theta_n`` [rad]: absolute link angles (theta_1 = handle).
* ``omega_1`` ... ``omega_n`` [rad/s]: their rates.
* ``x_J0, y_J0`` ... ``x_Jn, y_Jn`` [m]: joint positions in the cast frame
  (x horizontal in the casting plane, y up; the shoulder is the origin).
  J0 is the wrist (the handle's butt end), Jn the rod tip.
* ``x_elbow, y_elbow`` [m]: the elbow (the shoulder is at 0, 0).
* ``handle_angle`` [rad]: = theta_1.
* ``arm_s, arm_e, arm_w`` [rad]: commanded arm angles in the configured
  reading (absolute link angles or relative joint angles);
  ``arm_s_rate`` ... [rad/s] and ``arm_s_acc`` ... [rad/s²] likewise.

The Parquet file carries JSON metadata under the key ``flycast``: the rod
parameters, arm parameters, cast name/trajectory, dt and package version.
"""
