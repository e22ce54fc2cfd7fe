"""Parameters of a Cobot's flight software, named as PX4 names them.

Defaults are PX4's where the physics allows; where Titan changes the answer (a gravity of
1.352 m/s^2 and an air 4.4 times denser than Earth's give the baseline Cobot a thrust to weight
ratio near 50), the default is re-tuned for the Cobot and the description says so.
"""

from __future__ import annotations

from fsw.core.params import ParamSpec, fparam, iparam

ROTOR_GEOMETRY = [
    # Control allocation geometry (PX4 CA_ROTORn_*), FRD, numbered as the report's matrix M.
    fparam("CA_ROTOR0_PX", -0.1, -1.0, 1.0, "m", "Rotor 1 position x (rear right)"),
    fparam("CA_ROTOR0_PY", 0.1, -1.0, 1.0, "m", "Rotor 1 position y"),
    fparam("CA_ROTOR0_KM", -0.0102, -1.0, 1.0, "m", "Rotor 1 moment coefficient k_tau (sign: spin direction)"),
    fparam("CA_ROTOR1_PX", -0.1, -1.0, 1.0, "m", "Rotor 2 position x (rear left)"),
    fparam("CA_ROTOR1_PY", -0.1, -1.0, 1.0, "m", "Rotor 2 position y"),
    fparam("CA_ROTOR1_KM", 0.0102, -1.0, 1.0, "m", "Rotor 2 moment coefficient"),
    fparam("CA_ROTOR2_PX", 0.1, -1.0, 1.0, "m", "Rotor 3 position x (front left)"),
    fparam("CA_ROTOR2_PY", -0.1, -1.0, 1.0, "m", "Rotor 3 position y"),
    fparam("CA_ROTOR2_KM", -0.0102, -1.0, 1.0, "m", "Rotor 3 moment coefficient"),
    fparam("CA_ROTOR3_PX", 0.1, -1.0, 1.0, "m", "Rotor 4 position x (front right)"),
    fparam("CA_ROTOR3_PY", 0.1, -1.0, 1.0, "m", "Rotor 4 position y"),
    fparam("CA_ROTOR3_KM", 0.0102, -1.0, 1.0, "m", "Rotor 4 moment coefficient"),
]

RATE = [
    # Rate loop: with T/W near 50 the torque per unit output is about 4x PX4's reference quad.
    fparam("MC_ROLLRATE_P", 0.04, 0.0, 1.0, "", "Roll rate P gain (normalized torque per rad/s)"),
    fparam("MC_ROLLRATE_I", 0.04, 0.0, 1.0, "", "Roll rate I gain"),
    fparam("MC_ROLLRATE_D", 0.0006, 0.0, 0.1, "", "Roll rate D gain"),
    fparam("MC_PITCHRATE_P", 0.04, 0.0, 1.0, "", "Pitch rate P gain"),
    fparam("MC_PITCHRATE_I", 0.04, 0.0, 1.0, "", "Pitch rate I gain"),
    fparam("MC_PITCHRATE_D", 0.0006, 0.0, 0.1, "", "Pitch rate D gain"),
    fparam("MC_YAWRATE_P", 0.2, 0.0, 5.0, "", "Yaw rate P gain"),
    fparam("MC_YAWRATE_I", 0.1, 0.0, 5.0, "", "Yaw rate I gain"),
    fparam("MC_YAWRATE_D", 0.0, 0.0, 1.0, "", "Yaw rate D gain"),
    fparam("MC_RR_INT_LIM", 0.3, 0.0, 1.0, "", "Roll rate integrator limit"),
    fparam("MC_PR_INT_LIM", 0.3, 0.0, 1.0, "", "Pitch rate integrator limit"),
    fparam("MC_YR_INT_LIM", 0.3, 0.0, 1.0, "", "Yaw rate integrator limit"),
]

ATTITUDE = [
    fparam("MC_ROLL_P", 6.5, 0.0, 20.0, "1/s", "Roll angle P gain (PX4 default)"),
    fparam("MC_PITCH_P", 6.5, 0.0, 20.0, "1/s", "Pitch angle P gain"),
    fparam("MC_YAW_P", 2.8, 0.0, 10.0, "1/s", "Yaw angle P gain"),
    fparam("MC_YAW_WEIGHT", 0.4, 0.0, 1.0, "", "Yaw weight in the attitude error"),
    fparam("MC_ROLLRATE_MAX", 220.0, 0.0, 1800.0, "deg/s", "Max roll rate"),
    fparam("MC_PITCHRATE_MAX", 220.0, 0.0, 1800.0, "deg/s", "Max pitch rate"),
    fparam("MC_YAWRATE_MAX", 100.0, 0.0, 1800.0, "deg/s", "Max yaw rate"),
]

POSITION = [
    fparam("MPC_XY_P", 0.95, 0.0, 5.0, "1/s", "Horizontal position P gain (PX4 default)"),
    fparam("MPC_Z_P", 1.0, 0.0, 5.0, "1/s", "Vertical position P gain (PX4 default)"),
    # Titan's low gravity limits horizontal acceleration to g tan(tilt): gains scaled down.
    fparam("MPC_XY_VEL_P_ACC", 0.9, 0.0, 10.0, "1/s", "Horizontal velocity P gain (acceleration per velocity error)"),
    fparam("MPC_XY_VEL_I_ACC", 0.2, 0.0, 10.0, "1/s^2", "Horizontal velocity I gain"),
    fparam("MPC_XY_VEL_D_ACC", 0.1, 0.0, 2.0, "", "Horizontal velocity D gain"),
    fparam("MPC_Z_VEL_P_ACC", 2.0, 0.0, 15.0, "1/s", "Vertical velocity P gain"),
    fparam("MPC_Z_VEL_I_ACC", 1.0, 0.0, 10.0, "1/s^2", "Vertical velocity I gain"),
    fparam("MPC_Z_VEL_D_ACC", 0.0, 0.0, 2.0, "", "Vertical velocity D gain"),
    fparam("MPC_XY_VEL_MAX", 3.0, 0.0, 20.0, "m/s", "Max horizontal velocity"),
    fparam("MPC_XY_CRUISE", 1.7, 0.0, 20.0, "m/s", "Cruise speed of auto modes (report's optimal 1.7 m/s)"),
    fparam("MPC_Z_VEL_MAX_UP", 2.0, 0.1, 8.0, "m/s", "Max climb rate"),
    fparam("MPC_Z_VEL_MAX_DN", 1.0, 0.1, 4.0, "m/s", "Max descent rate"),
    fparam("MPC_ACC_HOR", 0.8, 0.1, 10.0, "m/s^2", "Horizontal acceleration of auto setpoints"),
    fparam("MPC_ACC_UP_MAX", 1.5, 0.1, 10.0, "m/s^2", "Max upward acceleration of auto setpoints"),
    fparam("MPC_ACC_DOWN_MAX", 0.8, 0.1, 10.0, "m/s^2", "Max downward acceleration of auto setpoints"),
    fparam("MPC_TILTMAX_AIR", 35.0, 5.0, 89.0, "deg", "Max tilt in the air"),
    fparam("MPC_THR_HOVER", 0.0068, 0.0001, 0.8, "", "Normalized collective thrust at hover (baseline Cobot on Titan, full battery)"),
    fparam("MPC_THR_MIN", 0.0005, 0.0, 0.5, "", "Min collective thrust in the air"),
    fparam("MPC_THR_MAX", 0.5, 0.0, 1.0, "", "Max collective thrust"),
    fparam("MPC_TKO_SPEED", 1.0, 0.1, 5.0, "m/s", "Takeoff climb rate"),
    fparam("MPC_LAND_SPEED", 0.5, 0.1, 5.0, "m/s", "Landing descent rate"),
    fparam("MPC_LAND_ALT1", 5.0, 0.0, 122.0, "m", "Below this height, descend at MPC_LAND_SPEED"),
    fparam("SS_GRAVITY", 1.352, 0.1, 30.0, "m/s^2", "Local gravity the controllers assume (Titan)"),
]

NAVIGATOR = [
    fparam("MIS_TAKEOFF_ALT", 2.5, 0.0, 80.0, "m", "Takeoff altitude above home (PX4 default)"),
    fparam("NAV_ACC_RAD", 1.0, 0.05, 200.0, "m", "Acceptance radius"),
    fparam("RTL_RETURN_ALT", 10.0, 0.0, 150.0, "m", "Return altitude above home (Cobot default)"),
    fparam("RTL_DESCEND_ALT", 5.0, 0.0, 100.0, "m", "Height above home at which RTL starts the descent"),
]

COMMANDER = [
    fparam("COM_DISARM_LAND", 2.0, -1.0, 20.0, "s", "Auto-disarm this long after landing (<= 0: never)"),
    fparam("COM_DISARM_PRFLT", 10.0, -1.0, 60.0, "s", "Auto-disarm if no takeoff this long after arming (<= 0: never)"),
    fparam("LNDMC_Z_VEL_MAX", 0.25, 0.05, 5.0, "m/s", "Land detector: max vertical speed"),
    fparam("LNDMC_XY_VEL_MAX", 0.5, 0.05, 5.0, "m/s", "Land detector: max horizontal speed"),
    fparam("LNDMC_TRIG_TIME", 1.0, 0.1, 10.0, "s", "Land detector: time the conditions must hold"),
    iparam("MAV_SYS_ID", 1, 1, 250, "", "MAVLink system id"),
    iparam("SYS_AUTOSTART", 4001, 0, 9999999, "", "Airframe (4001: generic quadcopter)"),
]

BATTERY = [
    iparam("BAT1_N_CELLS", 3, 1, 16, "", "Cells in series"),
    fparam("BAT1_CAPACITY", 2200.0, -1.0, 100000.0, "mAh", "Capacity"),
    fparam("BAT1_V_EMPTY", 3.5, 2.5, 4.5, "V", "Cell voltage when empty (under load)"),
    fparam("BAT1_V_CHARGED", 4.05, 3.0, 5.0, "V", "Cell voltage when full"),
    fparam("BAT1_R_INTERNAL", 0.05, -1.0, 0.2, "ohm", "Pack internal resistance"),
    fparam("BAT_LOW_THR", 0.15, 0.12, 0.5, "", "Low battery level"),
    fparam("BAT_CRIT_THR", 0.07, 0.05, 0.25, "", "Critical battery level"),
    fparam("BAT_EMERGEN_THR", 0.05, 0.03, 0.1, "", "Emergency battery level"),
]

ESTIMATOR: list[ParamSpec] = [
    # Estimator (PX4 attitude_estimator_q ATT_* / EKF2_* names).
]

FAILURE_INJECTION: list[ParamSpec] = [
    # Failure injection (PX4 SYS_FAILURE_EN).
]

ALL: list[ParamSpec] = (ROTOR_GEOMETRY + RATE + ATTITUDE + POSITION + NAVIGATOR + COMMANDER + BATTERY + ESTIMATOR
                        + FAILURE_INJECTION)
