"""One vocabulary of signal names, with units, for every layer.

The march's dataset, the finite-difference and identified linear models, the root loci, the
controllers and the design plants name the same physical signal the same way. Names carry
the unit as a suffix (``_m_s`` is m/s, ``_rad_s`` rad/s, ``_m_s2`` m/s^2, ``_N_m`` N m).
Signs follow docs/conventions.md: bending up, twist nose-up, aileron trailing edge down.

Sensor signals are measured at the sensor station (0.95 of the semi-span by default,
``coupled.SENSOR_STATION_FRAC``); the station is stated in each dataset's attributes.

Examples
--------
>>> from aeroservo import signals
>>> signals.UNITS[signals.TWIST_RATE]
'rad/s'
>>> signals.canonical("beta_rad")
'aileron_deflection_rad'
"""

from __future__ import annotations

__all__ = [
    "ACCELERATION_SENSORS",
    "ACTUATOR_DEFLECTION",
    "ACTUATOR_RATE",
    "AILERON_COMMAND",
    "AILERON_DEFLECTION",
    "BENDING",
    "BENDING_ACCELERATION",
    "BENDING_VELOCITY",
    "CL",
    "DESCRIPTIONS",
    "GUST_VELOCITY",
    "LIFT",
    "ROOT_BENDING_MOMENT",
    "SENSOR_SIGNALS",
    "TIP_BENDING",
    "TIP_TWIST",
    "TWIST",
    "TWIST_ACCELERATION",
    "TWIST_RATE",
    "UNITS",
    "VELOCITY_SENSORS",
    "canonical",
]

# ---------------------------------------------------------------- inputs
#: Aileron (surface) deflection, trailing edge down positive [rad].
AILERON_DEFLECTION = "aileron_deflection_rad"
#: Aileron command into the actuator [rad] (equal to the deflection for an ideal actuator).
AILERON_COMMAND = "aileron_command_rad"
#: Uniform vertical gust velocity, up positive [m/s].
GUST_VELOCITY = "gust_velocity_m_s"

# ---------------------------------------------------------------- sensors (sensor station)
BENDING = "bending_m"
TWIST = "twist_rad"
BENDING_VELOCITY = "bending_velocity_m_s"
TWIST_RATE = "twist_rate_rad_s"
BENDING_ACCELERATION = "bending_acceleration_m_s2"
TWIST_ACCELERATION = "twist_acceleration_rad_s2"

# ---------------------------------------------------------------- wing outputs
TIP_BENDING = "tip_bending_m"
TIP_TWIST = "tip_twist_rad"
ROOT_BENDING_MOMENT = "root_bending_moment_N_m"
CL = "CL"
LIFT = "lift_N"

# ---------------------------------------------------------------- actuator states
ACTUATOR_DEFLECTION = "actuator_deflection_rad"
ACTUATOR_RATE = "actuator_rate_rad_s"

#: The thesis's law (eq. 5.1) feeds back these two.
VELOCITY_SENSORS = (BENDING_VELOCITY, TWIST_RATE)
#: Acceleration sensors: the march hands a law the accelerations of the last accepted step
#: (a one-step delay), so a design plant must contain that delay too.
ACCELERATION_SENSORS = (BENDING_ACCELERATION, TWIST_ACCELERATION)
#: Everything the march's sensors measure at the sensor station.
SENSOR_SIGNALS = (BENDING, TWIST, BENDING_VELOCITY, TWIST_RATE, *ACCELERATION_SENSORS)

UNITS = {
    AILERON_DEFLECTION: "rad",
    AILERON_COMMAND: "rad",
    GUST_VELOCITY: "m/s",
    BENDING: "m",
    TWIST: "rad",
    BENDING_VELOCITY: "m/s",
    TWIST_RATE: "rad/s",
    BENDING_ACCELERATION: "m/s^2",
    TWIST_ACCELERATION: "rad/s^2",
    TIP_BENDING: "m",
    TIP_TWIST: "rad",
    ROOT_BENDING_MOMENT: "N m",
    CL: "1",
    LIFT: "N",
    ACTUATOR_DEFLECTION: "rad",
    ACTUATOR_RATE: "rad/s",
}

DESCRIPTIONS = {
    AILERON_DEFLECTION: "aileron deflection, trailing edge down positive",
    AILERON_COMMAND: "aileron command, trailing edge down positive",
    GUST_VELOCITY: "vertical gust velocity, up positive",
    BENDING: "bending deflection at the sensor station",
    TWIST: "twist at the sensor station, nose-up positive",
    BENDING_VELOCITY: "bending velocity at the sensor station",
    TWIST_RATE: "twist rate at the sensor station",
    BENDING_ACCELERATION: "bending acceleration at the sensor station",
    TWIST_ACCELERATION: "twist acceleration at the sensor station",
    TIP_BENDING: "tip deflection, up positive",
    TIP_TWIST: "tip twist, nose-up positive",
    ROOT_BENDING_MOMENT: "root bending moment, tip up positive",
    CL: "lift coefficient of the modelled wing",
    LIFT: "lift of the modelled wing",
    ACTUATOR_DEFLECTION: "actuator (surface) deflection state",
    ACTUATOR_RATE: "actuator (surface) rate state",
}

#: Names used before this vocabulary (files written by aeroservo <= 0.1.0 still load).
_DEPRECATED = {
    "beta_rad": AILERON_DEFLECTION,
    "aileron_rad": AILERON_DEFLECTION,
    "gust_m_s": GUST_VELOCITY,
    "actuator_beta_rad": ACTUATOR_DEFLECTION,
    "sensor_bending_velocity_m_s": BENDING_VELOCITY,
    "sensor_twist_rate_rad_s": TWIST_RATE,
    "sensor_bending_acceleration_m_s2": BENDING_ACCELERATION,
    "sensor_twist_acceleration_rad_s2": TWIST_ACCELERATION,
}


def canonical(name: str) -> str:
    """The current name of a signal, mapping the names of older files (deprecated)."""
    return _DEPRECATED.get(name, name)
