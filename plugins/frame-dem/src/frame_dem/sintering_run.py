"""Free sintering of a green body with the inertia-free solver: the run loop
(Euler steps of :class:`frame_dem.inertia_free.InertiaFreeDynamics`), its
observables, H5MD output and checkpoints (bit-identical resume).

Observables per sample (spec section 4), reduced units of
:mod:`frame_dem.sintering`:

- relative density rho = N (4/3) pi R^3 / V, V the extent volume measure of
  the centres (spec section 2; ``box`` for a cube, ``sphere`` for a ball);
- densification rate rho_dot / rho = -sum_a (dL_a/dt) / L_a from the
  velocities (the time derivative of the extent measure, exact for the
  current velocities) [1/time];
- rho_dot_n, rho_dot_t: radial and tangential motion about the centre of mass;
- Z in the inner region (the ``inner_fraction`` of the particles nearest the
  centre of mass at t = 0), against Arzt (3.23);
- bonds formed and broken, solver iterations and seconds.

Example
-------
>>> import numpy as np
>>> from frame_dem.sintering import SinteringLaw
>>> g = np.stack(np.meshgrid(*[np.arange(3) * 2.0] * 3, indexing="ij"), -1).reshape(-1, 3)   # 27 touching spheres
>>> run = SinteringRun(g, SinteringLaw(eta=0.1), shape="box", max_disp=1e-3)
>>> hist = run.advance(n_steps=20)
>>> bool(hist["rho_ratio"][-1] > 1.0)       # it densifies
True
"""

from __future__ import annotations

import math
import os
import time

import numpy as np

from frame import SimulationError, ValidationError

from .inertia_free import InertiaFreeDynamics, SolverState
from .sintering import Bonds, SinteringLaw, radial_tangential_rates, relative_density
from .stats import coordination

SERIES = (
    "step",
    "time",
    "dt",
    "rho",
    "rho_ratio",
    "rho_dot_over_rho",
    "rate_n",
    "rate_t",
    "z_inner",
    "z_all",
    "n_bonds",
    "bonds_formed",
    "bonds_broken",
    "iterations",
    "residual",
    "solve_seconds",
    "n_components",
)
UNITS = {"time": "t0", "dt": "t0", "rho_dot_over_rho": "1/t0", "rate_n": "1/t0", "rate_t": "1/t0"}


def densification_rate(pos, vel, shape: str = "box"):
    """rho_dot / rho = -(dV/dt)/V of the extent volume measure (spec section 2) for velocities v [1/time]."""
    d = pos - pos.mean(0)
    dv = vel - vel.mean(0)
    if shape == "box":
        L = 4.0 * np.mean(np.abs(d), 0)
        dL = 4.0 * np.mean(np.sign(d) * dv, 0)
        if np.any(L <= 0):
            return float("nan")  # degenerate body
        return float(-(dL / L).sum())
    if shape == "sphere":
        r = np.sqrt((d**2).sum(1))
        ok = r > 0
        R = np.mean(r)
        dR = np.mean((d[ok] * dv[ok]).sum(1) / r[ok]) * ok.mean()
        return float(-3.0 * dR / R)
    raise ValidationError(f"densification rate: unknown shape {shape!r} (box or sphere)")


class SinteringRun:
    """State and loop of one inertia-free sintering run.

    pos : initial centres (n, 3) [R]; law : :class:`SinteringLaw`;
    shape : volume measure (``box``, ``sphere``); inner_fraction : share of the
    particles (nearest the centre at t = 0) in the inner region;
    method, rtol, max_disp, dt_max : the solver and step control
    (:class:`InertiaFreeDynamics`).
    """

    def __init__(
        self,
        pos,
        law: SinteringLaw,
        shape: str = "box",
        inner_fraction: float = 0.5,
        method: str = "cg",
        rtol: float = 1e-8,
        max_disp: float = 2e-3,
        dt_max: float = math.inf,
        box=None,
        max_iter: int = 20000,
    ):
        pos = np.array(pos, float, copy=True)
        if pos.ndim != 2 or pos.shape[1] != 3 or len(pos) < 2:
            raise ValidationError(f"sintering: need (n >= 2, 3) positions, got shape {pos.shape}")
        if not np.all(np.isfinite(pos)):
            raise ValidationError("sintering: non-finite positions")
        if not (0 < inner_fraction <= 1):
            raise ValidationError(f"sintering: inner_fraction must be in (0, 1], got {inner_fraction}")
        self.law = law
        self.shape = shape
        self.dyn = InertiaFreeDynamics(
            law, method=method, rtol=rtol, max_disp=max_disp, dt_max=dt_max, box=box, max_iter=max_iter
        )
        self.pos = pos
        self.n = len(pos)
        self.bonds = Bonds(self.n)
        self.bonds.update(pos, law, box)
        if len(self.bonds.keys) == 0:
            raise ValidationError(
                f"sintering: no bonded pairs (no centre distance below r_bond = {law.r_bond} R): nothing sinters"
            )
        d = np.sqrt(((pos - pos.mean(0)) ** 2).sum(1))
        k = max(1, int(round(inner_fraction * self.n)))
        self.inner = np.sort(np.argsort(d, kind="stable")[:k])
        self.rho0 = relative_density(pos, shape, law.radius)
        self.v = None
        self.step = 0
        self.time = 0.0
        self.history = {k: [] for k in SERIES}
        self.solver_seconds = 0.0
        self.memory_bytes = 0

    # ------------------------------------------------------------- sampling
    def sample(self, v, dt, info: SolverState):
        pairs = self.bonds.pairs()
        z = coordination(self.n, pairs)
        rho = relative_density(self.pos, self.shape, self.law.radius)
        rn, rt = radial_tangential_rates(self.pos, v)
        row = {
            "step": self.step,
            "time": self.time,
            "dt": dt,
            "rho": rho,
            "rho_ratio": rho / self.rho0,
            "rho_dot_over_rho": densification_rate(self.pos, v, self.shape),
            "rate_n": rn,
            "rate_t": rt,
            "z_inner": float(z[self.inner].mean()),
            "z_all": float(z.mean()),
            "n_bonds": len(pairs),
            "bonds_formed": self.bonds.formed,
            "bonds_broken": self.bonds.broken,
            "iterations": info.iterations,
            "residual": info.residual,
            "solve_seconds": info.seconds_setup + info.seconds_solve + info.seconds_assembly,
            "n_components": info.n_components,
        }
        for k in SERIES:
            self.history[k].append(row[k])
        return row

    def advance(
        self,
        n_steps: int = 100,
        sample_every: int = 1,
        t_end: float | None = None,
        rho_stop: float | None = None,
        on_sample=None,
        should_stop=None,
    ):
        """Up to ``n_steps`` Euler steps (fewer if t reaches ``t_end`` or rho/rho0 reaches
        ``rho_stop``); samples before every ``sample_every``-th step. Returns the history."""
        for _ in range(int(n_steps)):
            if t_end is not None and self.time >= t_end:
                break
            if rho_stop is not None and self.history["rho_ratio"] and self.history["rho_ratio"][-1] >= rho_stop:
                break
            keys_before = self.bonds.keys
            new, v, dt, info = self.dyn.step(self.pos, self.bonds, v0=self.v, step=self.step)
            if t_end is not None and self.time + dt > t_end:
                dt = t_end - self.time
                new = self.pos + v * dt
            self.solver_seconds += info.seconds_setup + info.seconds_solve + info.seconds_assembly
            self.memory_bytes = max(self.memory_bytes, info.memory_bytes)
            if self.step % sample_every == 0:
                row = self.sample(v, dt, info)
                if on_sample is not None:
                    on_sample(row, self, v)
            if not np.all(np.isfinite(new)):
                raise SimulationError(f"sintering step {self.step}: non-finite positions")
            self.pos = new
            self.v = v if len(keys_before) == len(self.bonds.keys) else None
            self.time += dt
            self.step += 1
            if should_stop is not None and should_stop(self):
                break
        return {k: np.asarray(v) for k, v in self.history.items()}

    # ---------------------------------------------------------- checkpoints
    def state(self) -> dict:
        d = {
            "pos": self.pos,
            "bonds": self.bonds.keys,
            "step": self.step,
            "time": self.time,
            "rho0": self.rho0,
            "inner": self.inner,
            "broken": self.bonds.broken,
            "formed": self.bonds.formed,
            "solver_seconds": self.solver_seconds,
            "memory_bytes": self.memory_bytes,
            "has_v": self.v is not None,
        }
        if self.v is not None:
            d["v"] = self.v
        for k, v in self.history.items():
            d[f"history/{k}"] = np.asarray(v, float)
        return d

    def restore(self, d: dict):
        self.pos = np.asarray(d["pos"], float)
        self.bonds.keys = np.asarray(d["bonds"], np.int64)
        self.bonds.broken, self.bonds.formed = int(d["broken"]), int(d["formed"])
        self.step, self.time, self.rho0 = int(d["step"]), float(d["time"]), float(d["rho0"])
        self.inner = np.asarray(d["inner"], np.int64)
        self.solver_seconds, self.memory_bytes = float(d["solver_seconds"]), int(d["memory_bytes"])
        self.v = np.asarray(d["v"], float) if bool(d["has_v"]) else None
        ints = ("step", "n_bonds", "bonds_formed", "bonds_broken", "iterations", "n_components")
        keys = [k[len("history/") :] for k in d if k.startswith("history/")]
        self.history = {k: [] for k in SERIES}
        for k in keys:
            self.history[k] = [int(x) if k in ints else float(x) for x in np.asarray(d[f"history/{k}"])]


def run_phase(
    run: SinteringRun,
    label: str,
    n_steps: int,
    sample_every: int,
    frame_every: int,
    writer=None,
    t_end=None,
    rho_stop=None,
    progress=False,
    extra=None,
    frame_positions=None,
):
    """Advance ``run`` under the current :class:`frame.runctl.RunControl`: checkpoint file
    ``<out>/checkpoints/nnn-<label>.h5`` (every ``checkpoint_wall`` seconds, on
    SIGINT/SIGTERM and at the end), resume from it, H5MD frames every ``frame_every``
    steps and observables every sample through ``writer`` (an H5MDWriter or None).
    ``extra(run, v)``: more scalar columns per sample (dict), kept in ``run.history``,
    checkpointed and written with the others; ``frame_positions(pos)``: the positions
    a frame stores (e.g. wrapped into the box)."""
    from frame import State, runctl
    from frame.io.h5md import write_checkpoint
    from frame.io.record import mismatched_checkpoint, read_run_checkpoint

    ctl = runctl.current()
    path = ctl.next_checkpoint(label) if ctl is not None else None
    if ctl is not None and ctl.resume and path and os.path.exists(path):
        data, attrs = read_run_checkpoint(path)
        try:
            run.restore(data)
        except (ValueError, TypeError, KeyError, IndexError) as exc:
            raise mismatched_checkpoint(path, exc) from None
        if writer is not None:
            writer._truncate(run.step - 1)
        if attrs.get("done"):
            return run
    masses = np.ones(run.n)
    types = np.zeros(run.n, np.int64)

    def save(done=False):
        if path:
            write_checkpoint(path, run.state(), {"label": label, "done": int(done), **ctl.checkpoint_attrs()})

    last = [time.perf_counter()]

    def on_sample(row, r, v):
        more = extra(r, v) if extra is not None else {}
        for k, x in more.items():
            r.history.setdefault(k, []).append(float(x))
        if writer is not None:
            obs = {
                k: row[k] for k in SERIES if k not in ("step", "time", "solve_seconds")
            }  # no timings: a resumed file is bit-identical
            obs.update(more)
            writer.write_observable("sintering", r.step, r.time, obs, UNITS)
            if r.step % frame_every == 0:
                q = r.pos if frame_positions is None else frame_positions(r.pos)
                writer.write_frame(
                    State(
                        step=r.step, time=r.time, box=writer.box, masses=masses, types=types, positions=q, velocities=v
                    )
                )
        if progress and r.step % max(1, 10 * sample_every) == 0:
            import sys

            print(
                f"{label}: step {r.step}, t = {r.time:.4g}, rho/rho0 = {row['rho_ratio']:.4f}, "
                f"Z_inner = {row['z_inner']:.2f}, CG iterations {row['iterations']}",
                file=sys.stderr,
            )

    def should_stop(r):
        sig = runctl.pending_interrupt()
        if sig is not None:
            save()
            import signal as _signal

            name = {_signal.SIGINT: "SIGINT", _signal.SIGTERM: "SIGTERM"}.get(sig, f"signal {sig}")
            raise runctl.RunInterrupted(
                f"{name} at step {r.step} of {label}" + (f"; checkpoint written to {path}" if path else ""),
                signum=sig,
                step=r.step,
            )
        if ctl is not None and ctl.checkpoint_wall and time.perf_counter() - last[0] > ctl.checkpoint_wall:
            save()
            last[0] = time.perf_counter()
        return False

    run.advance(
        n_steps=n_steps - run.step,
        sample_every=sample_every,
        t_end=t_end,
        rho_stop=rho_stop,
        on_sample=on_sample,
        should_stop=should_stop,
    )
    save(done=True)
    return run
