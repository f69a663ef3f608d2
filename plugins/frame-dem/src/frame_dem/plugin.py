"""Hook implementations of frame-dem (entry point ``dem`` in group ``frame``)."""

from __future__ import annotations

import frame


@frame.hookimpl
def register_terms(register):
    from .terms import CONTACT_SPEC, COUBE_SPEC, DIE_SPEC, REPULSION_SPEC, SINTERING_SPEC

    for spec in (REPULSION_SPEC, CONTACT_SPEC, COUBE_SPEC, DIE_SPEC, SINTERING_SPEC):
        register(spec)


@frame.hookimpl
def register_term_implementations(register):
    from .numba_impl import NumbaContact, NumbaCoube, NumbaDie, NumbaRepulsion, NumbaSintering

    register("numba", "dem_repulsion", NumbaRepulsion)
    register("numba", "dem_contact", NumbaContact)
    register("numba", "dem_coube", NumbaCoube)
    register("numba", "dem_die", NumbaDie)
    register("numba", "dem_sintering", NumbaSintering)


@frame.hookimpl
def register_integrators(register):
    from .integrators import Damped, Fire, Growth, InertiaFree, Overdamped, Pressing

    register("dem_overdamped", Overdamped)
    register("dem_damped", Damped)
    register("dem_pressing", Pressing)
    register("dem_grow", Growth)
    register("dem_fire", Fire)
    register("inertia_free", InertiaFree)


@frame.hookimpl
def register_integrator_implementations(register):
    from .numba_impl import NumbaDamped, NumbaFire, NumbaGrowth, NumbaInertiaFree, NumbaOverdamped, NumbaPressing

    register("numba", "dem_overdamped", NumbaOverdamped)
    register("numba", "dem_damped", NumbaDamped)
    register("numba", "dem_pressing", NumbaPressing)
    register("numba", "dem_grow", NumbaGrowth)
    register("numba", "dem_fire", NumbaFire)
    register("numba", "inertia_free", NumbaInertiaFree)


@frame.hookimpl
def register_observables(register):
    from .observables import ExtentObservable, PressingObservable, SinteringObservable

    register("dem_extent", ExtentObservable)
    register("dem_pressing", PressingObservable)
    register("dem_sintering", SinteringObservable)


@frame.hookimpl
def register_scenes(register):
    from .scenes import PackingScene, PressingScene
    from .sintering_scenes import SinteringCrackScene, SinteringMassScanScene, SinteringScene

    register(PackingScene)
    register(PressingScene)
    register(SinteringScene)
    register(SinteringMassScanScene)
    register(SinteringCrackScene)
