"""liftmj: optimal sagittal lifting motions of a planar 5-link human, simulated in MuJoCo."""

from __future__ import annotations

from importlib import metadata as _metadata

from liftmj.task import JOINTS as JOINTS
from liftmj.task import Load as Load
from liftmj.task import Niosh as Niosh
from liftmj.task import Penalties as Penalties
from liftmj.task import Subject as Subject
from liftmj.task import Task as Task

try:
    __version__ = _metadata.version("liftmj")
except _metadata.PackageNotFoundError:  # a source tree that was never installed
    __version__ = "0.0.0+unknown"
