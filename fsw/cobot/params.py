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
    iparam("MC_AIRMODE", 0, 0, 1, "", "Airmode: raise the collective to keep roll/pitch torque (PX4 default off)"),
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
    fparam("MIS_DIST_1WP", 500.0, -1.0, 10000.0, "m", "Max distance from home to the first waypoint (<= 0: no check)"),
    fparam("MIS_DIST_WPS", 1000.0, -1.0, 10000.0, "m", "Max distance between two waypoints (<= 0: no check)"),
]

MANUAL = [
    # Manual control (PX4 manual_control, flight tasks, mc_att_control, mc_rate_control)
    fparam("COM_RC_LOSS_T", 0.5, 0.0, 35.0, "s", "Manual control is lost this long after the last stick input"),
    # Titan: PX4's 10 m/s is three times the Cobot's MPC_XY_VEL_MAX, and g tan(35 deg) is 0.95 m/s^2.
    fparam("MPC_VEL_MANUAL", 3.0, 0.5, 20.0, "m/s", "Position mode: horizontal speed at full stick (Cobot default)"),
    fparam("MPC_HOLD_DZ", 0.1, 0.0, 1.0, "", "Stick deadzone of the piloted modes (and position hold)"),
    fparam("MPC_XY_MAN_EXPO", 0.6, 0.0, 1.0, "", "Position mode: horizontal stick expo (0 linear, 1 cubic)"),
    fparam("MPC_Z_MAN_EXPO", 0.6, 0.0, 1.0, "", "Altitude and position modes: throttle stick expo"),
    fparam("MPC_YAW_EXPO", 0.6, 0.0, 1.0, "", "Yaw stick expo"),
    fparam("MPC_HOLD_MAX_XY", 0.8, 0.0, 3.0, "m/s", "Hold the position once slower than this (0: at once)"),
    fparam("MPC_HOLD_MAX_Z", 0.6, 0.0, 3.0, "m/s", "Hold the altitude once slower than this (0: at once)"),
    fparam("MPC_MAN_TILT_MAX", 35.0, 1.0, 70.0, "deg", "Stabilized and altitude modes: tilt at full stick"),
    # PX4's 150 deg/s assumes its MC_YAWRATE_MAX of 200; the Cobot's attitude loop stops at 100.
    fparam("MPC_MAN_Y_MAX", 100.0, 0.0, 400.0, "deg/s", "Yaw rate at full stick (Cobot default: MC_YAWRATE_MAX)"),
    # Titan: PX4's 0.08 is 12 times the Cobot's hover thrust; 0.001 keeps about PX4's 16 % of hover.
    fparam("MPC_MANTHR_MIN", 0.001, 0.0, 1.0, "", "Stabilized and acro: thrust at the lowest throttle (Cobot default)"),
    iparam("MPC_THR_CURVE", 0, 0, 2, "", "Throttle curve: 0 or 2 mid-stick is MPC_THR_HOVER, 1 linear"),
    fparam("MC_ACRO_R_MAX", 100.0, 0.0, 1800.0, "deg/s", "Acro: roll rate at full stick"),
    fparam("MC_ACRO_P_MAX", 100.0, 0.0, 1800.0, "deg/s", "Acro: pitch rate at full stick"),
    fparam("MC_ACRO_Y_MAX", 100.0, 0.0, 1800.0, "deg/s", "Acro: yaw rate at full stick"),
    fparam("MC_ACRO_EXPO", 0.0, 0.0, 1.0, "", "Acro: roll and pitch expo"),
    fparam("MC_ACRO_EXPO_Y", 0.0, 0.0, 1.0, "", "Acro: yaw expo"),
    fparam("MC_ACRO_SUPEXPO", 0.0, 0.0, 0.95, "", "Acro: roll and pitch super expo"),
    fparam("MC_ACRO_SUPEXPOY", 0.0, 0.0, 0.95, "", "Acro: yaw super expo"),
]

FAILSAFE = [
    # Data link (PX4 commander): loss of the ground station's HEARTBEAT
    fparam("COM_DL_LOSS_T", 10.0, 5.0, 300.0, "s", "Data-link loss time-out"),
    iparam("NAV_DLL_ACT", 0, 0, 6, "", "Data-link loss action: 0 off, 1 hold, 2 return, 3 land, 5 terminate, 6 disarm"),
    iparam("COM_DLL_EXCEPT", 0, 0, 31, "", "Data-link loss exceptions: 1 mission, 2 hold/auto modes, 4 offboard"),
    # Manual control (RC or MANUAL_CONTROL)
    iparam("NAV_RCL_ACT", 2, 0, 6, "", "Manual-control loss action (as NAV_DLL_ACT)"),
    iparam("COM_RCL_EXCEPT", 0, 0, 31, "", "Manual-control loss exceptions (as COM_DLL_EXCEPT)"),
    # Offboard
    fparam("COM_OF_LOSS_T", 1.0, 0.0, 60.0, "s", "Offboard setpoint loss time-out"),
    iparam("COM_OBL_RC_ACT", 0, 0, 7, "", "Offboard loss action: 0 position, 1 altitude, 2 stabilized, 3 return, 4 land, "
           "5 hold, 6 terminate, 7 disarm"),
    # Battery
    iparam("COM_LOW_BAT_ACT", 0, 0, 3, "", "Battery failsafe: 0 warn, 1 return (critical), 2 land (critical), "
           "3 return at critical, land at emergency"),
    # Geofence (the cylinder around home)
    fparam("GF_MAX_HOR_DIST", 0.0, 0.0, 10000.0, "m", "Max horizontal distance from home (0: off)"),
    fparam("GF_MAX_VER_DIST", 0.0, 0.0, 10000.0, "m", "Max height above home (0: off)"),
    iparam("GF_ACTION", 1, 0, 5, "", "Geofence action: 0 none, 1 warn, 2 hold, 3 return, 4 terminate, 5 land"),
    # Failure detector and actuator failures
    iparam("FD_FAIL_R", 60, 0, 180, "deg", "Roll angle beyond which the attitude has failed (0: off)"),
    iparam("FD_FAIL_P", 60, 0, 180, "deg", "Pitch angle beyond which the attitude has failed (0: off)"),
    fparam("FD_FAIL_R_TTRI", 0.3, 0.02, 5.0, "s", "Time the roll limit must be exceeded"),
    fparam("FD_FAIL_P_TTRI", 0.3, 0.02, 5.0, "s", "Time the pitch limit must be exceeded"),
    iparam("FD_ACT_EN", 1, 0, 1, "", "Detect motor failures from the ESC telemetry"),
    iparam("FD_ACT_MOT_TOUT", 100, 10, 10000, "ms", "Time an ESC must under-deliver before a motor failure"),
    iparam("COM_ACT_FAIL_ACT", 0, 0, 4, "", "Motor failure action: 0 warn, 1 hold, 2 land, 3 return, 4 terminate"),
    iparam("CBRK_FLIGHTTERM", 121212, 0, 121212, "", "Circuit breaker of flight termination (121212: disabled)"),
    fparam("COM_SPOOLUP_TIME", 1.0, 0.0, 5.0, "s", "After arming, failures disarm instead of terminating"),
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
    fparam("ATT_W_ACC", 0.2, 0.0, 1.0, "1/s", "Weight of the gravity (tilt) reference in the attitude filter"),
    # Titan's field is 5e-5 gauss against 2e-5 gauss of noise: a light weight, as PX4's default.
    fparam("ATT_W_MAG", 0.1, 0.0, 1.0, "1/s", "Weight of the magnetometer (yaw) reference"),
    # The bias integrates the weighted correction: 0.05 damps the tilt loop critically (PX4's 0.1:
    # 0.71) and the yaw loop at 0.71 (0.5), and feeds half as much heading noise into the bias.
    fparam("ATT_W_GYRO_BIAS", 0.05, 0.0, 1.0, "1/s", "Gyro bias learning weight (Cobot default)"),
    fparam("ATT_BIAS_MAX", 0.05, 0.0, 2.0, "rad/s", "Max gyro bias the filter learns"),
    fparam("ATT_MAG_DECL", 0.0, -180.0, 180.0, "deg", "Magnetic declination"),
    fparam("EKF2_ACC_NOISE", 0.35, 0.01, 5.0, "m/s^2", "Accelerometer noise of the velocity prediction (1 sigma a step)"),
    # The VIO fix is good to a few cm (SIM_NAV_NOISE 0.03 m, SIM_NAV_VNOISE 0.02 m/s): PX4's GNSS
    # figures (0.5 m, 0.3 m/s) would ignore most of it.
    fparam("EKF2_GPS_P_NOISE", 0.1, 0.01, 10.0, "m", "Min fix position noise (eph, epv when larger) (Cobot default)"),
    fparam("EKF2_GPS_V_NOISE", 0.05, 0.01, 5.0, "m/s", "Fix velocity noise (Cobot default)"),
    fparam("EKF2_BARO_NOISE", 0.2, 0.01, 15.0, "m", "Barometer noise (Cobot default; SIM_BARO_NOISE 0.1 m)"),
    fparam("EKF2_GPS_P_GATE", 5.0, 1.0, 10.0, "SD", "Gate of the fix position innovation"),
    fparam("EKF2_GPS_V_GATE", 5.0, 1.0, 10.0, "SD", "Gate of the fix velocity innovation"),
    fparam("EKF2_BARO_GATE", 5.0, 1.0, 10.0, "SD", "Gate of the barometer innovation"),
    # A 2 deg tilt error is 0.047 m/s^2 of acceleration on Titan: 0.1 m of drift in 2 s (PX4: 5 s).
    iparam("EKF2_NOAID_TOUT", 2_000_000, 500_000, 10_000_000, "us", "Dead reckoning limit: position invalid this long "
           "after the last fused fix (Cobot default)"),
]

FAILURE_INJECTION: list[ParamSpec] = [
    # Failure injection (PX4 SYS_FAILURE_EN). PX4 reads it at boot; here every command reads it.
    iparam("SYS_FAILURE_EN", 0, 0, 1, "", "Allow MAV_CMD_INJECT_FAILURE (failures can easily cause crashes)"),
]

ALL: list[ParamSpec] = (ROTOR_GEOMETRY + RATE + ATTITUDE + POSITION + NAVIGATOR + FAILSAFE + COMMANDER + BATTERY + ESTIMATOR
                        + FAILURE_INJECTION + MANUAL)
