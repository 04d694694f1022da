"""Results of runs: labelled datasets (netCDF), atomic writes, checkpoints, modal fits."""

from aeroservo.results.checkpoints import (
    CHECKPOINT_FORMAT,
    CHECKPOINT_VERSION,
    CheckpointPolicy,
    load_checkpoint,
    save_checkpoint,
)
from aeroservo.results.dataset import (
    NETCDF_ENGINE,
    atomic_write,
    build_run_dataset,
    package_versions,
    read_dataset,
    write_dataset_atomic,
)
from aeroservo.results.errors import ResultsFileError
from aeroservo.results.modal_fit import ModeFit, dominant_mode
from aeroservo.results.summary import MarchSummary, march_summary

__all__ = [
    "CHECKPOINT_FORMAT",
    "CHECKPOINT_VERSION",
    "NETCDF_ENGINE",
    "CheckpointPolicy",
    "MarchSummary",
    "ModeFit",
    "ResultsFileError",
    "atomic_write",
    "build_run_dataset",
    "dominant_mode",
    "load_checkpoint",
    "march_summary",
    "package_versions",
    "read_dataset",
    "save_checkpoint",
    "write_dataset_atomic",
]
