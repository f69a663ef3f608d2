"""Command line: ``frame list``, ``frame run``, ``frame analyse``, ``frame tradeoff``, ``frame sweep``.

Examples
--------
    frame list
    frame show lj.fluid
    frame run lj.fluid --set n_steps=2000 --out runs/lj
    frame run lj.fluid --set n_steps=2000 --out runs/lj --dry-run
    frame run lj.fluid --resume runs/lj          # after a kill or Ctrl-C
    frame analyse runs/lj --set skip_samples=50  # the stored run analysed again
    frame tradeoff lj.fluid --knob dt=0.002,0.005,0.01 --set n_steps=2000
    frame sweep mdpd.young,mdpd.meniscus --param A_sl=-40,-35 --with k_s=12.5,3 --metric contact_angle
"""

from __future__ import annotations

import argparse
import json
import os
import sys
import traceback

from .errors import FrameError
from .registry import get_registry


def _parse_sets(cls, items):
    out = {}
    for it in items or []:
        if "=" not in it:
            raise FrameError(f"--set expects key=value, got {it!r}")
        k, v = it.split("=", 1)
        if k.strip() in out:
            raise FrameError(f"--set {k.strip()} given twice: give each parameter once")
        out[k.strip()] = cls.parse_value(k.strip(), v.strip())
    return out


def _parse_backend_options(items) -> dict:
    """``--backend-option KEY=VALUE`` items -> dict (ints, floats, true/false/none parsed)."""
    from .simulation import parse_option_value

    out = {}
    for item in items or ():
        if "=" not in item:
            raise FrameError(f"--backend-option expects KEY=VALUE, got {item!r}")
        k, v = (x.strip() for x in item.split("=", 1))
        out[k] = parse_option_value(v)
    return out


def cmd_list(args):
    reg = get_registry()
    impls = reg.implementations()
    print("plugins:")
    for name, what in reg.plugins():
        print(f"  {name:28s} {what}")
    print("backends:")
    for name in sorted(reg.backends):
        print(f"  {name:28s} [{reg.source('backends', name)}]")
    print("terms:")
    for kind, spec in sorted(reg.terms.items()):
        prov = f"  provides: {', '.join(spec.provides)}" if getattr(spec, "provides", ()) else ""
        print(f"  {kind:28s} backends: {', '.join(impls.get(kind, [])) or '-'}{prov}  [{reg.source('terms', kind)}]")
    print("integrators:")
    for name, cls in sorted(reg.integrators.items()):
        prov = f"  provides: {', '.join(cls.provides)}" if getattr(cls, "provides", ()) else ""
        print(
            f"  {name:28s} backends: {', '.join(impls.get(name, [])) or '-'}{prov}  [{reg.source('integrators', name)}]"
        )
    print("observables:")
    for name in sorted(reg.observables):
        print(f"  {name:28s} [{reg.source('observables', name)}]")
    print("scenes:")
    for name, cls in sorted(reg.scenes.items()):
        desc = getattr(cls, "description", "")
        presets = ", ".join(getattr(cls, "presets", {}) or {})
        print(f"  {name:28s} {desc}  presets: {presets}  [{reg.source('scenes', name)}]")
    return 0


def _fmt(v) -> str:
    if v is None:
        return "-"
    if isinstance(v, float):
        return f"{v:g}"
    return str(v)


def cmd_show(args):
    """Every parameter of a scene: default, the preset's value, unit, bounds, doc."""
    from .scene import scene

    cls = get_registry().scene(args.scene)
    sc = scene(args.scene, preset=args.preset)
    print(f"{cls.name}: {cls.description}")
    doc = (cls.__doc__ or "").strip().splitlines()
    if doc:
        print("  " + doc[0])
    print(
        f"units: {getattr(cls, 'units', '?')}   presets: {', '.join(cls.presets)}   "
        f"backends: {', '.join(cls.supported_backends()) or 'any'}"
    )
    print(
        f"preset {args.preset!r}: {json.dumps(cls.presets[args.preset]) if cls.presets[args.preset] else '(defaults)'}"
    )
    rows = []
    for p in cls.parameters:
        lo = "" if p.low is None else ("[" if p.low_inclusive else "(") + _fmt(p.low)
        hi = "" if p.high is None else _fmt(p.high) + "]"
        bounds = f"{lo or '(-inf'}, {hi or 'inf)'}" if (p.low is not None or p.high is not None) else ""
        if p.choices:
            bounds = "one of " + "|".join(map(str, p.choices))
        rows.append((p.name, _fmt(p.default), _fmt(sc.params[p.name]), p.unit or "-", p.kind.__name__, bounds, p.doc))
    head = ("parameter", "default", args.preset, "unit", "type", "bounds", "doc")
    w = [max(len(str(r[k])) for r in rows + [head]) for k in range(6)]
    print("  ".join(h.ljust(w[k]) if k < 6 else h for k, h in enumerate(head)))
    for r in rows:
        print("  ".join(str(c).ljust(w[k]) if k < 6 else str(c) for k, c in enumerate(r)))
    knobs = {**cls.tradeoff_knobs, **cls.tradeoff_backend_knobs}
    if knobs:

        def end(d):
            return {"low": "smallest", "high": "largest"}.get(d, repr(d))

        print(
            "trade-off knobs (most accurate end): "
            + ", ".join(
                f"{k} ({end(d)}{', statistical' if k in getattr(cls, 'tradeoff_statistical_knobs', ()) else ''}"
                f"{', backend option' if k in cls.tradeoff_backend_knobs else ''})"
                for k, d in knobs.items()
            )
        )
        print(f"trade-off metrics: {', '.join(cls.tradeoff_metrics) or 'none'}")
        refs = getattr(cls, "tradeoff_references", {})
        if refs:
            print("analytic references: " + ", ".join(f"{k} = {v}" for k, v in refs.items()))
    return 0


def _resumed_scene(args, cls, overrides):
    """The scene that ``--resume DIR`` continues, rebuilt from DIR/run.json: its preset,
    parameters, backend and backend options (others given on the line are refused)."""
    from .scene import read_run_record, scene

    if args.out and os.path.abspath(args.out) != os.path.abspath(args.resume):
        raise FrameError("--resume DIR continues DIR: do not give another --out")
    doc = read_run_record(args.resume, args.scene)
    preset = doc.get("preset", "default")
    if args.preset is not None and args.preset != preset:
        raise FrameError(
            f"--resume continues the run with its own preset: it ran with preset {preset!r}, not {args.preset!r}"
        )
    backend = args.backend if args.backend is not None else doc.get("backend")
    bopts = (
        _parse_backend_options(args.backend_option) if args.backend_option else dict(doc.get("backend_options") or {})
    )
    given = dict(doc.get("parameters", {}))
    for k, v in overrides.items():
        if k in given and cls.validate({**given, k: v})[k] != given[k]:
            raise FrameError(f"--resume continues the run with its own parameters: {k} was {given[k]!r}")
    return scene(args.scene, preset=preset, backend=backend, backend_options=bopts, **given)


def cmd_run(args):
    from .runctl import output_rank
    from .scene import scene

    cls = get_registry().scene(args.scene)
    overrides = _parse_sets(cls, args.set)
    command = ["frame"] + list(args.argv)
    if args.resume:
        sc = _resumed_scene(args, cls, overrides)
        out = args.resume
    else:
        sc = scene(
            args.scene,
            preset=args.preset or "default",
            backend=args.backend,
            backend_options=_parse_backend_options(args.backend_option),
            **overrides,
        )
        out = args.out or f"runs/{args.scene}"
    if args.dry_run:
        doc = sc.dry_run(out=out, resume=bool(args.resume), overwrite=args.overwrite)
        if not output_rank():
            return 0
        est = doc.get("estimated_wall_seconds")
        mem = doc["memory"]
        memory = f"peak memory about {mem['peak']} ({mem['available']} available)"
        print(json.dumps(doc, indent=2, default=str))
        if est is not None:
            print(
                f"would run {args.scene} ({doc['n_particles']} particles x {doc['planned_steps']} steps) into "
                f"{out}: about {est:.3g} s of simulation (+ set-up), from a {doc['probe']['steps_timed']}-step "
                f"probe; {memory}",
                file=sys.stderr,
            )
        else:
            print(f"would run {args.scene} into {out}: {memory}", file=sys.stderr)
        cm = doc.get("cost_model")
        if cm is not None:
            r24 = cm.get("ranks_for_24_h")
            print(
                f"cost model: {cm['hours']:.3g} h on {cm['ranks']} rank(s); "
                + (f"{r24} ranks for 24 h" if r24 else "no rank count finishes in 24 h")
                + f" ({cm.get('source', '')})",
                file=sys.stderr,
            )
        return 0
    res = sc.run(
        out=out,
        progress=not args.quiet,
        resume=bool(args.resume),
        overwrite=args.overwrite,
        checkpoint_every=args.checkpoint_every,
        checkpoint_wall=args.checkpoint_wall,
        command=command,
    )
    rows = {k: r.to_dict() for k, r in res.scalars().items()}
    if output_rank():  # under MPI every rank has the results: rank 0 prints them
        print(
            json.dumps({"scene": args.scene, "out": out, "status": "complete", "results": rows}, indent=2, default=str)
        )
    return 0


def cmd_analyse(args):
    """``frame analyse DIR [--set KEY=VALUE ...]``: a stored run analysed again."""
    from .scene import analyse_run

    rec = os.path.join(args.dir, "run.json")
    overrides = {}
    if args.set:
        try:
            with open(rec) as fh:
                name = json.load(fh)["scene"]
        except (OSError, ValueError, KeyError, TypeError):
            raise FrameError(f"nothing to analyse in {args.dir!r}: no readable run.json there") from None
        overrides = _parse_sets(get_registry().scene(name), args.set)
    res = analyse_run(args.dir, overrides)
    rows = {k: r.to_dict() for k, r in res.scalars().items()}
    print(
        json.dumps(
            {"scene": res.scene, "analysed": args.dir, "summary": res.files["summary"], "results": rows},
            indent=2,
            default=str,
        )
    )
    return 0


def cmd_tradeoff(args):
    from .tradeoff import reanalyse, run_tradeoff

    cls = get_registry().scene(args.scene)
    if not args.knob and not args.from_dir:
        raise FrameError("name a knob (--knob NAME=v1,v2,...) or an earlier report to re-analyse (--from DIR)")
    if args.knob and args.from_dir:
        raise FrameError("--from re-analyses an earlier report: give no --knob with it")
    grid = {}
    for item in args.knob or []:
        if "=" not in item:
            raise FrameError(f"--knob expects NAME=v1,v2,..., got {item!r}")
        name, vals = item.split("=", 1)
        name = name.strip()
        if name in grid:
            raise FrameError(f"--knob {name} given twice")
        # typed by run_tradeoff: a scene knob as its parameter, a backend knob as a backend option
        grid[name] = [v.strip() for v in vals.split(",") if v.strip()]
    tol = {}
    for item in args.tolerance or []:
        if "=" not in item:
            raise FrameError(f"--tolerance expects METRIC=REL or METRIC=abs:VALUE, got {item!r}")
        k, v = item.split("=", 1)
        tol[k.strip()] = v.strip()
    ref = args.reference
    if ref not in ("best", "extrapolate"):
        try:
            ref = float(ref)
        except ValueError:
            raise FrameError(f"--reference expects best, extrapolate or a number, got {ref!r}") from None
    if args.from_dir:
        doc = reanalyse(
            args.from_dir,
            out=args.out,
            scene=args.scene,
            tolerance=tol,
            reference=ref,
            reference_metric=args.reference_metric,
            confidence=args.confidence,
            order=args.order,
        )
    else:
        doc = run_tradeoff(
            args.scene,
            grid=grid,
            preset=args.preset,
            overrides=_parse_sets(cls, args.set),
            backend=args.backend,
            out=args.out or f"runs/tradeoff-{args.scene}-{'-'.join(grid)}",
            reference=ref,
            reference_metric=args.reference_metric,
            progress=not args.quiet,
            seeds=args.seeds,
            tolerance=tol,
            confidence=args.confidence,
            order=args.order,
            log=sys.stderr,
            fixed_time=not args.fixed_steps,
            jobs=args.jobs,
            backend_options=_parse_backend_options(args.backend_option),
        )
    with open(doc["files"]["md"]) as fh:
        print(fh.read())
    print(f"wrote {doc['files']['json']}, {doc['files']['csv']}, {doc['files']['md']}, {doc['files']['png']}")
    return 0


def cmd_sweep(args):
    from .sweep import run_sweep

    reg = get_registry()
    scenes = [x.strip() for x in args.scene.split(",") if x.strip()]
    cls = reg.scene(scenes[0])

    def split(item, what):
        if "=" not in item:
            raise FrameError(f"{what} expects NAME=v1,v2,..., got {item!r}")
        k, v = item.split("=", 1)
        return k.strip(), [x.strip() for x in v.split(",") if x.strip()]

    name, values = split(args.param, "--param")
    with_ = dict(split(w, "--with") for w in args.with_ or [])
    doc = run_sweep(
        scenes,
        name,
        values,
        with_=with_,
        metrics=args.metric or None,
        preset=args.preset,
        overrides=_parse_sets(cls, args.set),
        backend=args.backend,
        out=args.out or f"runs/sweep-{'+'.join(scenes)}-{name}",
        progress=not args.quiet and args.jobs == 1,
        jobs=args.jobs,
        log=sys.stderr,
        backend_options=_parse_backend_options(args.backend_option),
    )
    cols = ["scene", name, *with_] + [c for m in doc["metrics"] for c in (m, f"{m}_error")]
    print("  ".join(f"{c:>18s}" for c in cols))
    for r in doc["rows"]:
        print(
            "  ".join(f"{r[c]:>18.6g}" if isinstance(r.get(c), float) else f"{str(r.get(c, '')):>18s}" for c in cols)
            + (f"  failed: {r['failed']}" if "failed" in r else "")
        )
    print(f"wrote {doc['files']['json']}, {doc['files']['csv']}, {doc['files']['png']}")
    return 0


def _version() -> str:
    from .scene import git_commit, versions

    v = versions()
    commit = git_commit()
    return (
        f"frame {v.get('frame')}"
        + (f" (git {commit})" if commit else "")
        + f"; python {v['python']}, numpy {v.get('numpy')}, numba {v.get('numba')}, openmm {v.get('openmm')}"
    )


class _VersionAction(argparse.Action):
    """``--version``: the versions are read only when asked for (reading every package's
    metadata and git cost 0.17 s at every command)."""

    def __call__(self, parser, namespace, values, option_string=None):
        print(_version())
        parser.exit(0)


def _positive_int(text):
    try:
        v = int(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"expected a positive integer, got {text!r}") from None
    if v < 1:
        raise argparse.ArgumentTypeError(f"expected a positive integer, got {text!r}")
    return v


def _positive_float(text):
    try:
        v = float(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"expected a positive number, got {text!r}") from None
    if not (v > 0 and v < float("inf")):
        raise argparse.ArgumentTypeError(f"expected a positive finite number, got {text!r}")
    return v


def build_parser() -> argparse.ArgumentParser:
    p = argparse.ArgumentParser(
        prog="frame",
        description="frame: particle simulation across scales (DEM powders, many-body DPD, atomistic wetting)",
    )
    p.add_argument("--version", action=_VersionAction, nargs=0, help="show frame's version and exit")
    p.add_argument("--debug", action="store_true", help="show the full traceback of an error")
    sub = p.add_subparsers(dest="cmd", required=True, metavar="COMMAND")
    sub.add_parser(
        "list",
        help="plugins, backends, terms, integrators, observables, scenes",
        description="List what is installed: plugins, backends, terms (with the backends that run "
        "them), integrators, observables and scenes.",
    )
    s = sub.add_parser(
        "show",
        help="a scene's parameters: default, preset value, unit, bounds, doc",
        description="Print every parameter of SCENE with its default, the preset's value, unit, "
        "type, bounds and documentation.",
    )
    s.add_argument("scene", help="scene name (see 'frame list')")
    s.add_argument("--preset", default="default", help="preset whose values to show (default: %(default)s)")
    r = sub.add_parser(
        "run",
        help="run a scene",
        description="Run SCENE into an output folder: H5MD "
        "trajectory, summary.json, PNG plots, checkpoints/ (resumable).",
    )
    r.add_argument("scene", help="scene name (see 'frame list')")
    r.add_argument(
        "--preset",
        default=None,
        help="parameter preset: default (small) or paper (thesis size); with --resume only the run's own",
    )
    r.add_argument(
        "--set",
        action="append",
        metavar="KEY=VALUE",
        help="override a parameter (repeatable); 'frame show SCENE' lists them",
    )
    r.add_argument("--backend", default=None, help="backend (numba, reference, openmm, lammps; default: the scene's)")
    r.add_argument(
        "--backend-option",
        action="append",
        metavar="KEY=VALUE",
        help="option of the backend (repeatable): threads, skin (numba); platform, precision, threads, "
        "device_index (openmm)",
    )
    r.add_argument("--out", default=None, help="output folder (default: runs/SCENE); must be new or empty")
    r.add_argument("--overwrite", action="store_true", help="replace an earlier frame run in --out")
    r.add_argument(
        "--resume",
        metavar="DIR",
        default=None,
        help="continue the interrupted run in DIR from its checkpoints (same scene and settings)",
    )
    r.add_argument(
        "--dry-run",
        action="store_true",
        help="validate everything and estimate the cost (wall time, peak memory) without running (nothing is written)",
    )
    r.add_argument(
        "--checkpoint-every",
        type=_positive_int,
        default=None,
        metavar="STEPS",
        help="also checkpoint every STEPS steps of each phase (default: by wall time only)",
    )
    r.add_argument(
        "--checkpoint-wall",
        type=_positive_float,
        default=600.0,
        metavar="SECONDS",
        help="checkpoint every SECONDS of wall time in each phase (default: %(default)g)",
    )
    r.add_argument("--quiet", action="store_true", help="no progress bar")
    t = sub.add_parser(
        "tradeoff",
        help="cost against error across knobs, bias separated from noise",
        description="Run SCENE at each value (or grid point) of its declared trade-off knobs, "
        "SEEDS times each, and report each metric's value and deviation from a "
        "reference with errors and a significance flag, the cost, each metric's "
        "Pareto front and, with --tolerance, the cheapest setting that qualifies "
        "(JSON, CSV, Markdown, PNG). `frame show SCENE` lists the knobs.",
    )
    t.add_argument("scene", help="scene name")
    t.add_argument(
        "--knob",
        action="append",
        metavar="NAME=v1,v2,...",
        help="a declared knob and its values; twice for a grid (e.g. dt x skin)",
    )
    t.add_argument(
        "--from",
        dest="from_dir",
        metavar="DIR",
        default=None,
        help="re-analyse the report in DIR (other --tolerance, --reference, --confidence) without running anything",
    )
    t.add_argument(
        "--seeds",
        type=_positive_int,
        default=1,
        metavar="K",
        help="replicate runs per point (seeds seed, seed+1, ...); K >= 3: errors from the replicates",
    )
    t.add_argument(
        "--tolerance",
        action="append",
        metavar="METRIC=REL|METRIC=abs:VALUE",
        help="name the cheapest setting whose deviation is within this tolerance (repeatable)",
    )
    t.add_argument("--confidence", type=float, default=0.95, help="confidence of flags and bounds (default 0.95)")
    t.add_argument(
        "--reference",
        default="best",
        help="best (the most accurate run, with its error), extrapolate (fit v0 + a x^p to the "
        "exact limit) or an analytic VALUE",
    )
    t.add_argument("--reference-metric", default=None, help="the metric an analytic --reference VALUE is for")
    t.add_argument("--order", type=float, default=None, help="fix the order p of the extrapolation")
    t.add_argument(
        "--fixed-steps",
        action="store_true",
        help="with a dt knob, keep the step counts as given (default: the scene's step-count "
        "parameters are scaled by dt0/dt so that every point simulates the same time)",
    )
    t.add_argument("--preset", default="default", help="parameter preset")
    t.add_argument("--set", action="append", metavar="KEY=VALUE", help="override a parameter (repeatable)")
    t.add_argument("--backend", default=None, help="backend")
    t.add_argument(
        "--backend-option",
        action="append",
        metavar="KEY=VALUE",
        help="option of the backend of every run (repeatable): threads, skin (numba); platform, precision, "
        "threads, device_index (openmm)",
    )
    t.add_argument("--out", default=None, help="output folder (default: runs/tradeoff-SCENE-KNOBS)")
    t.add_argument("--quiet", action="store_true", help="no progress bars")
    t.add_argument(
        "--jobs",
        type=_positive_int,
        default=1,
        metavar="N",
        help="points run side by side, each backend on cores/N threads (default 1). Finished points in "
        "the output folder are reused, interrupted ones resumed: a stopped study started again runs only "
        "what is missing",
    )
    a = sub.add_parser(
        "analyse",
        help="analyse a stored run again (other analysis parameters), without running it",
        description="Read DIR/rundata.h5 of a finished run of a staged scene and run the scene's analysis "
        "and plots again, with the analysis parameters changed by --set (frame show SCENE lists "
        "them). The new summary.json and plots go to DIR/analyses/<changes>/ beside the old.",
    )
    a.add_argument("dir", help="the run folder (the --out of frame run)")
    a.add_argument("--set", action="append", metavar="KEY=VALUE", help="change an analysis parameter (repeatable)")
    w = sub.add_parser(
        "sweep",
        help="run scenes over the values of one parameter: one table, one plot",
        description="Run each SCENE (comma separated) at each value of one parameter and tabulate "
        "and plot the chosen results with their errors (JSON, CSV, PNG).",
    )
    w.add_argument("scene", help="scene name, or several comma separated (the same parameter in each)")
    w.add_argument("--param", required=True, metavar="NAME=v1,v2,...", help="the parameter and its values")
    w.add_argument(
        "--with",
        dest="with_",
        action="append",
        metavar="NAME=v1,v2,...",
        help="another parameter zipped along (as many values; repeatable)",
    )
    w.add_argument(
        "--metric", action="append", help="result to tabulate (repeatable; default: the scenes' trade-off metrics)"
    )
    w.add_argument("--preset", default="default", help="parameter preset")
    w.add_argument("--set", action="append", metavar="KEY=VALUE", help="override a parameter (repeatable)")
    w.add_argument("--backend", default=None, help="backend")
    w.add_argument(
        "--backend-option",
        action="append",
        metavar="KEY=VALUE",
        help="option of the backend of every run (repeatable): threads, skin (numba); platform, precision, "
        "threads, device_index (openmm)",
    )
    w.add_argument("--out", default=None, help="output folder (default: runs/sweep-SCENES-PARAM)")
    w.add_argument("--quiet", action="store_true", help="no progress bars")
    w.add_argument(
        "--jobs",
        type=_positive_int,
        default=1,
        metavar="N",
        help="points run side by side, each backend on cores/N threads (default 1). Finished points in "
        "the output folder are reused, interrupted ones resumed: a stopped study started again runs only "
        "what is missing",
    )
    return p


def _one_line_warnings() -> None:
    """frame's own warnings (a setting beyond its trade-off table ...) as one line each,
    ``frame: warning: ...``, on stderr; others as Python prints them."""
    import warnings

    from .scene import UntestedSetting

    plain = warnings.showwarning

    def show(message, category, filename, lineno, file=None, line=None):
        if issubclass(category, UntestedSetting):
            print(f"frame: warning: {message}", file=sys.stderr)
            return
        plain(message, category, filename, lineno, file, line)

    warnings.showwarning = show


def main(argv=None) -> int:
    import errno

    from .runctl import RunInterrupted

    argv = list(sys.argv[1:] if argv is None else argv)
    _one_line_warnings()
    debug = "--debug" in argv  # accepted anywhere on the line
    p = build_parser()
    args = p.parse_args([a for a in argv if a != "--debug"])
    args.debug = debug
    args.argv = argv
    try:
        commands = {
            "list": cmd_list,
            "show": cmd_show,
            "run": cmd_run,
            "analyse": cmd_analyse,
            "tradeoff": cmd_tradeoff,
            "sweep": cmd_sweep,
        }
        return commands[args.cmd](args)
    except RunInterrupted as exc:
        if args.debug:
            traceback.print_exc()
        return _interrupted(args, exc)
    except KeyboardInterrupt as exc:
        if args.debug:
            traceback.print_exc()
        return _failed(exc, "interrupted (no checkpoint written)", 130)
    except FrameError as exc:
        if args.debug:
            traceback.print_exc()
        # 1 for a damaged file (DamagedFileError), 2 for bad input
        return _failed(exc, f"error: {exc}", getattr(exc, "exit_code", 2))
    except BrokenPipeError:
        # the reader went away (``frame show X | head``): not an error of the run
        try:
            sys.stdout = open(os.devnull, "w")
        except OSError:
            pass
        return 0
    except OSError as exc:
        if args.debug:
            traceback.print_exc()
        what = "disk full: " if exc.errno == errno.ENOSPC else ""
        if getattr(args, "cmd", None) != "run":
            code = _failed(exc, f"error: {what}{exc}", 1)
        else:
            code = _failed(
                exc,
                f"error: {what}{exc}; the checkpoints written so far are intact (resume with --resume once the "
                f"cause is fixed)",
                1,
            )
        from .io.h5md import FULL_DISK

        if exc.errno == errno.ENOSPC and FULL_DISK["seen"]:
            # HDF5 would try its unwritable buffers once more at the interpreter's exit, and
            # crash there: every file frame reports on is closed or released, so leave now
            sys.stdout.flush()
            sys.stderr.flush()
            os._exit(code)
        return code


def _interrupted(args, exc) -> int:
    """Report an interrupt (under MPI every rank stopped at the same step: each says so,
    rank 0 alone gives the resume command); its exit code, 128 + the signal."""
    from .mpi import who
    from .runctl import output_rank

    rank = who()
    print(f"frame: interrupted: {exc}" + (f" ({rank})" if rank else ""), file=sys.stderr)
    if not output_rank():
        return exc.exit_code
    if args.cmd == "run":
        out = args.resume or args.out or f"runs/{args.scene}"
        print(f"frame: resume with: frame run {args.scene} --resume {out}", file=sys.stderr)
    else:
        print(
            f"frame: the {args.cmd} stopped; the scenes it finished kept their folders, the interrupted one "
            f"its checkpoint (resume it with frame run SCENE --resume FOLDER)",
            file=sys.stderr,
        )
    return exc.exit_code


def _failed(exc, text: str, code: int) -> int:
    """Print ``frame: TEXT`` and return ``code``. Under a launch of several ranks: an error
    every rank met alike (before any collective call, or shared by rank 0) is printed by
    rank 0 alone; any other names its rank and ends every rank with ``code``
    (:func:`frame.mpi.end_failed_rank`), since the others would wait for it forever."""
    from .mpi import collectives_started, end_failed_rank, launch_size, who
    from .runctl import output_rank

    if launch_size() == 1:
        print(f"frame: {text}", file=sys.stderr)
        return code
    if getattr(exc, "all_ranks", False) or not collectives_started():
        if output_rank():
            print(f"frame: {text}", file=sys.stderr)
        return code
    print(f"frame: {who()}: {text}; ending every rank", file=sys.stderr)
    end_failed_rank(code)
    return code


if __name__ == "__main__":
    sys.exit(main())
