"""Control laws and actuator models for the trailing-edge surfaces (the aileron, or several)."""

from aeroservo.controllers.actuators import ACTUATOR_HOLDS, Actuator, SurfaceActuators
from aeroservo.controllers.bands import SpeedBands
from aeroservo.controllers.base import DELAYED_SENSORS, Controller, SensorNoise, tustin
from aeroservo.controllers.files import (
    CONTROLLER_FORMAT,
    CONTROLLER_FORMAT_VERSION,
    ControllerFile,
    case_stamp,
    controller_from_dict,
    load_controller,
    read_controller_file,
    save_controller,
)
from aeroservo.controllers.laws import (
    GAIN_CONVENTIONS,
    SensorReadings,
    StateSpaceController,
    StaticOutputFeedback,
    VelocityFeedback,
)
from aeroservo.controllers.loop import close_loop, noise_input_name

__all__ = [
    "ACTUATOR_HOLDS",
    "CONTROLLER_FORMAT",
    "CONTROLLER_FORMAT_VERSION",
    "Actuator",
    "ControllerFile",
    "DELAYED_SENSORS",
    "GAIN_CONVENTIONS",
    "Controller",
    "SensorNoise",
    "SensorReadings",
    "SpeedBands",
    "StateSpaceController",
    "StaticOutputFeedback",
    "SurfaceActuators",
    "VelocityFeedback",
    "case_stamp",
    "close_loop",
    "controller_from_dict",
    "load_controller",
    "noise_input_name",
    "read_controller_file",
    "save_controller",
    "tustin",
]
