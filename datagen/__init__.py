"""datagen: a dual rotor - ball bearing - casing simulator and dataset generator."""
from importlib.metadata import PackageNotFoundError, version

from .config import ConfigError, load_config
from .simulate import SimResult, SimulationDiverged, simulate

try:
    __version__ = version("rotorbench")
except PackageNotFoundError:  # running from a source tree that is not installed
    __version__ = "0.0.0"

__all__ = ["ConfigError", "SimResult", "SimulationDiverged", "load_config", "simulate",
           "__version__"]
