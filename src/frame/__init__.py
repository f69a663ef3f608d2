"""frame — particle simulation across scales with one API.

>>> import frame
>>> scene = frame.scene("lj.fluid", n_cells=3, n_equil=10, n_steps=200)
>>> res = scene.run(out=None, progress=False)
>>> "pressure" in res
True
"""

from __future__ import annotations

__version__ = "0.1.0"

from .backends.base import Backend, Engine, State
from .backends.numba_backend import NumbaBackend
from .backends.openmm_backend import OpenMMBackend
from .backends.reference import ReferenceBackend
from .errors import DamagedFileError, FrameError, RegistryError, SimulationError, UnsupportedError, ValidationError
from .forcefield import ForceField, Param, ResolvedTerm, Term, TermSpec
from .hookspecs import hookimpl
from .integrators import Integrator, Langevin, VelocityVerlet
from .observables import (
    MSD,
    RDF,
    At,
    BlockMaps,
    MapObservable,
    Momentum,
    Observable,
    Periodic,
    Result,
    Thermo,
    block_average,
    yeh_hummer,
)
from .registry import Registry, get_registry, register_plugin, unregister_plugin
from .runctl import RunControl, RunInterrupted
from .rundata import RunData
from .scene import Scene, SceneResult, analyse_run, scene, versions
from .simulation import Simulation, make_backend
from .system import Box, System, Topology, fcc_lattice, maxwell_boltzmann
from .terms import lj_term

__all__ = [
    "Backend",
    "Engine",
    "State",
    "NumbaBackend",
    "OpenMMBackend",
    "ReferenceBackend",
    "DamagedFileError",
    "FrameError",
    "RegistryError",
    "SimulationError",
    "UnsupportedError",
    "ValidationError",
    "ForceField",
    "Param",
    "ResolvedTerm",
    "Term",
    "TermSpec",
    "hookimpl",
    "Integrator",
    "Langevin",
    "VelocityVerlet",
    "MSD",
    "yeh_hummer",
    "RDF",
    "At",
    "BlockMaps",
    "MapObservable",
    "Momentum",
    "Observable",
    "Periodic",
    "Result",
    "Thermo",
    "block_average",
    "Registry",
    "get_registry",
    "register_plugin",
    "unregister_plugin",
    "RunData",
    "Scene",
    "SceneResult",
    "analyse_run",
    "scene",
    "versions",
    "Simulation",
    "Box",
    "System",
    "Topology",
    "fcc_lattice",
    "maxwell_boltzmann",
    "lj_term",
    "RunControl",
    "RunInterrupted",
    "make_backend",
]
