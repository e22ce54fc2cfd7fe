"""The simulator's declared parameters: Titan's environment, the Cobot airframe, the cave, the radio.

Defaults come from the Shapeshifter report (shared/PAPER.md, by section) or, where the report is
silent, from the cited hardware. Derived quantities (rotor coefficients, heater power, battery
energy) are computed from these in `airframe.py` and `battery.py`, never written as literals.
"""

from __future__ import annotations

from fsw.core.keys import MAX_BAYS
from fsw.core.params import ParamSpec, fparam, iparam
from sim_bridge import thermal

TITAN = [
    # "Energy-efficiency analysis on Titan via simulations"
    fparam("SIM_GRAVITY", 1.352, 0.1, 30.0, "m/s^2", "Surface gravity of Titan"),
    fparam("SIM_RHO", 5.4, 0.01, 50.0, "kg/m^3", "Atmospheric density at the surface"),
    fparam("SIM_T_SURF", 94.0, 50.0, 400.0, "K", "Surface temperature (-179 C)"),
    fparam("SIM_P_SURF", 1467.0, 1.0, 5000.0, "hPa", "Surface pressure (Huygens HASI)"),
    fparam("SIM_MOLAR_M", 0.0279, 0.001, 0.1, "kg/mol", "Mean molar mass of the atmosphere (N2, CH4)"),
    fparam("SIM_MAG_N", 0.00005, -1.0, 1.0, "gauss", "Ambient field north (Saturn's, at Titan: a few nT)"),
    fparam("SIM_MAG_E", 0.0, -1.0, 1.0, "gauss", "Ambient field east"),
    fparam("SIM_MAG_D", 0.00002, -1.0, 1.0, "gauss", "Ambient field down"),
    fparam("SIM_ORIGIN_LAT", -14.5, -90.0, 90.0, "deg", "Latitude of the world origin (Sotra Patera)"),
    fparam("SIM_ORIGIN_LON", -40.0, -180.0, 180.0, "deg", "Longitude of the world origin"),
    fparam("SIM_ORIGIN_ALT", 0.0, -10000.0, 10000.0, "m", "Altitude of the world origin"),
    fparam("SIM_TERR_AMP", 0.6, 0.0, 20.0, "m", "Amplitude of the gentle hills beyond the landing pad"),
    fparam("SIM_TERR_PAD", 30.0, 0.0, 500.0, "m", "Radius of the flat pad around the Home-base"),
    iparam("SIM_SEED", 1, 0, 2**31 - 1, "", "Seed of terrain and sensor noise"),
]

AIRFRAME = [
    # "Prototype and design considerations", "Science payload and platform's design"
    fparam("SIM_MASS", 1.1, 0.1, 20.0, "kg", "Cobot baseline mass"),
    fparam("SIM_SIZE_X", 0.4, 0.05, 2.0, "m", "Cobot length"),
    fparam("SIM_SIZE_Y", 0.4, 0.05, 2.0, "m", "Cobot width"),
    fparam("SIM_SIZE_Z", 0.2, 0.02, 1.0, "m", "Cobot height"),
    fparam("SIM_ARM_C", 0.1, 0.01, 1.0, "m", "Rotor offset along x and y from the centre (c = a/sqrt 2)"),
    fparam("SIM_PROP_D", 0.1524, 0.02, 1.0, "m", "Propeller diameter (6 inch)"),
    fparam("SIM_PROP_CT", 0.1, 0.01, 0.5, "", "Propeller thrust coefficient, T = CT rho n^2 D^4 (n in rev/s)"),
    fparam("SIM_ETA_P", 0.6, 0.05, 1.0, "", "Propeller efficiency (Dynamic model)"),
    fparam("SIM_ETA_M", 0.85, 0.05, 1.0, "", "Motor efficiency (Dynamic model)"),
    fparam("SIM_ETA_C", 0.95, 0.05, 1.0, "", "Motor controller efficiency (Dynamic model)"),
    fparam("SIM_MOT_KV", 2300.0, 100.0, 10000.0, "rpm/V", "Motor velocity constant (EMax 2300 kV)"),
    fparam("SIM_MOT_R", 0.1, 0.001, 5.0, "ohm", "Motor winding resistance"),
    fparam("SIM_MOT_TAU", 0.02, 0.001, 1.0, "s", "Time constant of the motor speed response"),
    # Declared: a fixed-pitch propeller spun backwards (a reversible ESC, as Betaflight's turtle
    # mode runs it) pushes the other way with a fraction of its forward thrust.
    fparam("SIM_PROP_REV", 0.5, 0.0, 1.0, "", "Thrust of a propeller spun backwards, per unit of forward thrust"),
    fparam("SIM_CD", 2.1, 0.0, 5.0, "", "Body drag coefficient on Titan (Energy efficiency analysis)"),
    fparam("SIM_DRAG_H", 0.08, 0.0, 1.0, "m", "Drag height h, flying: rotor to base"),
    fparam("SIM_DRAG_L", 0.2, 0.0, 1.0, "m", "Drag radius l of the cylindrical shell"),
    fparam("SIM_DRAG_W", 0.4, 0.0, 2.0, "m", "Drag width w of the cylinder"),
    fparam("SIM_FRICTION", 0.8, 0.0, 2.0, "", "Ground friction coefficient"),
    # Rolling resistance (Dynamic model): tau = C_rr (r . n) l, from 0.01 on consolidated soil to
    # 0.2 on loose sand. The pad is consolidated; the hills beyond are declared sandier.
    fparam("SIM_CRR_PAD", 0.01, 0.0, 0.5, "", "Rolling resistance coefficient C_rr of the pad"),
    fparam("SIM_CRR_HILLS", 0.1, 0.0, 0.5, "", "Rolling resistance coefficient C_rr of the terrain beyond the pad"),
    # Battery: "three-cell Li-ion, 2200 mAh"
    iparam("SIM_BAT_CELLS", 3, 1, 12, "", "Battery cells in series"),
    fparam("SIM_BAT_CAP", 2200.0, 10.0, 100000.0, "mAh", "Battery capacity"),
    fparam("SIM_BAT_R", 0.05, 0.0, 2.0, "ohm", "Battery internal resistance"),
    # Avionics loads of the baseline power budget, W
    fparam("SIM_P_THERMOC", 1.0, 0.0, 50.0, "W", "Thermocouple"),
    fparam("SIM_P_RADMON", 0.1, 0.0, 50.0, "W", "Radiation monitor"),
    fparam("SIM_P_AUTOPIL", 1.0, 0.0, 50.0, "W", "Autopilot and IMU"),
    fparam("SIM_P_COMPUTER", 3.0, 0.0, 50.0, "W", "Companion computer"),
    fparam("SIM_P_CAMERAS", 1.0, 0.0, 50.0, "W", "Stereo cameras"),
    fparam("SIM_P_RADIO", 4.0, 0.0, 50.0, "W", "Radio"),
    # Heater from the insulation formula ("Thermal insulation analysis")
    fparam("SIM_INS_K", 0.004, 0.0001, 1.0, "W/mK", "Aerogel thermal conductivity"),
    fparam("SIM_INS_R1", 0.1, 0.01, 1.0, "m", "Inner radius of the insulating shell"),
    fparam("SIM_INS_THICK", 0.01, 0.001, 0.5, "m", "Aerogel thickness"),
    fparam("SIM_T_INSIDE", 273.15, 200.0, 350.0, "K", "Interior temperature kept by the heater"),
    fparam("SIM_HEATER_EFF", 0.95, 0.05, 1.0, "", "Heater efficiency"),
    fparam("SIM_HEATER_MAX", 15.0, 0.0, 100.0, "W", "Heater's electrical power at full duty"),
    fparam("SIM_SMP_W", 1.0, 0.0, 20.0, "W", "Sampler's power while its motor or vacuum runs (report: 1 W)"),
]

SENSORS = [
    fparam("SIM_ACC_NOISE", 0.05, 0.0, 5.0, "m/s^2", "Accelerometer white noise (1 sigma)"),
    fparam("SIM_GYRO_NOISE", 0.004, 0.0, 1.0, "rad/s", "Gyroscope white noise"),
    fparam("SIM_GYRO_BIAS_RW", 0.0002, 0.0, 0.1, "rad/s/sqrt(s)", "Gyroscope bias random walk"),
    fparam("SIM_BARO_NOISE", 0.1, 0.0, 10.0, "m", "Barometric altitude noise"),
    fparam("SIM_MAG_NOISE", 0.00002, 0.0, 1.0, "gauss", "Magnetometer noise"),
    fparam("SIM_NAV_RATE", 10.0, 1.0, 250.0, "Hz", "Rate of the navigation (VIO) fix"),
    fparam("SIM_NAV_NOISE", 0.03, 0.0, 10.0, "m", "Navigation fix position white noise"),
    fparam("SIM_NAV_DRIFT", 0.002, 0.0, 1.0, "m/sqrt(s)", "Navigation fix position random walk (VIO drift)"),
    fparam("SIM_NAV_VNOISE", 0.02, 0.0, 5.0, "m/s", "Navigation fix velocity noise"),
]

LOCKSTEP = [
    fparam("SIM_RATE", 250.0, 10.0, 2000.0, "Hz", "Physics and HIL rate"),
    fparam("SIM_LOCK_TMO", 1.0, 0.01, 60.0, "s", "Wall time a vehicle may stay silent before it leaves the barrier"),
]

CAVE = [
    # "Flying and Flying-array": the comm-chain explores a cryovolcanic lava tube; the report's
    # LAMP map ("Autonomy") is of a subsurface void about 200 m long. Default: a tube 180 m long
    # running west from (70 E, -60 N), 60 m south of the Home-base and beside it, clear of the pad
    # and the spawn rows, inside the default terrain grid; no point inside sees the Home-base.
    iparam("SIM_CAVE_EN", 1, 0, 1, "", "Build the lava tube (1) or not (0)"),
    fparam("SIM_CAVE_E", 70.0, -2000.0, 2000.0, "m", "East of the middle of the tube's entrance"),
    fparam("SIM_CAVE_N", -60.0, -2000.0, 2000.0, "m", "North of the middle of the tube's entrance"),
    fparam("SIM_CAVE_HDG", 270.0, 0.0, 360.0, "deg", "Direction from the entrance inward, clockwise from north"),
    fparam("SIM_CAVE_LEN", 180.0, 10.0, 2000.0, "m", "Length of the tube's interior"),
    fparam("SIM_CAVE_W", 5.0, 1.0, 50.0, "m", "Width of the tube's interior"),
    fparam("SIM_CAVE_H", 3.5, 1.0, 50.0, "m", "Height of the tube's interior above its floor"),
]

RADIO = [
    # "Communications": the mesh experiment held about 700 kbit/s over 4 nodes about 40 m apart.
    fparam("SIM_RADIO_PERIOD", 0.25, 0.01, 10.0, "s", "Simulation time between propagation tables on sim/links"),
    fparam("SIM_RADIO_R_OPEN", 300.0, 1.0, 100000.0, "m", "Range in the open with line of sight (assumed: low-power 2.4 GHz, dipoles)"),
    fparam("SIM_RADIO_R_CAVE", 80.0, 1.0, 100000.0, "m", "Range in a cave with line of sight (40 m hops well inside, a comm chain's 55 m ones below the knee)"),
    fparam("SIM_RADIO_NLOS_F", 0.3, 0.0, 1.0, "", "Range factor without line of sight (through walls or terrain)"),
    fparam("SIM_RADIO_KNEE", 0.7, 0.0, 0.99, "", "Fraction of the range up to which the loss stays at its floor"),
    fparam("SIM_RADIO_LOSS0", 0.01, 0.0, 1.0, "", "Frame loss well inside range"),
    iparam("SIM_RADIO_BW", 2200000, 1000, 100000000, "bit/s", "Channel rate of a link well inside range (the air is shared: 700 kbit/s end to end over 3 hops, bench/radio_mesh.py)"),
    fparam("SIM_RADIO_BWEDGE", 0.1, 0.0, 1.0, "", "Fraction of the bandwidth left at the edge of range (rate adaptation)"),
    fparam("SIM_RADIO_HB_H", 1.5, 0.0, 50.0, "m", "Height of the Home-base antenna above the ground"),
]

# The Home-base's bays and their chargers (sim_bridge/homebase.py)
HOMEBASE = [
    iparam("SIM_HB_BAYS", 4, 0, MAX_BAYS, "", "Home-base: charging bays round the lander"),
    fparam("SIM_HB_BAY_R", 1.6, 1.0, 10.0, "m", "Home-base: the bays' distance from the lander's centre"),
    fparam("SIM_HB_BAY_T", 293.15, 94.0, 350.0, "K", "Home-base: the lander's interior, the warm end of a bay's heat path"),
    fparam("SIM_CHG_CC_A", 2.2, 0.01, 20.0, "A", "Bay charger: constant current (1 C of the Cobot's pack)"),
    fparam("SIM_CHG_CUT_A", 0.22, 0.001, 5.0, "A", "Bay charger: the cut-off current that ends a charge (C/10)"),
    fparam("SIM_CHG_CELL_V", 4.18, 3.5, 4.4, "V", "Bay charger: the cell voltage held in the constant-voltage phase"),
    fparam("SIM_CHG_EFF", 0.9, 0.3, 1.0, "", "Bay charger: efficiency, output over input"),
]

ALL: list[ParamSpec] = TITAN + AIRFRAME + SENSORS + LOCKSTEP + CAVE + RADIO + thermal.PARAMS + HOMEBASE
