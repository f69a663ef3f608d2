"""The trade-off report on a synthetic scene whose observable is known exactly:
x(dt) = x0 + a dt^p + N(0, sigma), cost 1/dt per time unit. The report must
recover the order, flag deviations at the nominal false-alarm rate, and pick
the cheapest setting within a tolerance."""

import json
import math

import numpy as np
import pytest

import frame
from frame import Param
from frame.errors import SimulationError, ValidationError
from frame.observables import Result
from frame.tradeoff import fit_extrapolation, pareto_front, replicate_statistics, run_tradeoff, two_sided, welch_dof

DTS = [0.01, 0.02, 0.04, 0.08]


class BiasScene(frame.Scene):
    """x = x0 + a dt^p + Gaussian noise of standard deviation sigma (the error it reports)."""

    name = "synthetic.bias"
    description = "synthetic observable with a known bias and noise"
    parameters = [
        Param("dt", 0.01, "tau", "time step", low=0, low_inclusive=False),
        Param("skin", 0.3, "sigma", "a knob that changes the cost only", low=0),
        Param("x0", 1.0, "", "exact value"),
        Param("a", 10.0, "", "bias amplitude"),
        Param("p", 2.0, "", "order of the bias"),
        Param("sigma", 1e-3, "", "noise standard deviation (the reported error)", low=0),
        Param("report_error", True, "", "report sigma as the error (else none)", kind=bool),
        Param("fail_above", 1e9, "tau", "dt beyond which the run blows up"),
        Param("seed", 1, "", "random seed", low=0, kind=int),
        Param("n_steps", 1000, "", "steps (scaled by a dt scan)", low=1, kind=int),
    ]
    presets = {"default": {}}
    tradeoff_time_steps = ("n_steps",)
    tradeoff_knobs = {"dt": "low", "skin": "low"}
    tradeoff_backend_knobs = {"threads": "low"}  # a backend option: the cost scales with it
    tradeoff_metrics = ("x", "drift")
    tradeoff_references = {"drift": 0.0}

    def simulate(self, out, progress):
        """The synthetic numbers, as the run's data (the analysis reads them back)."""
        p = self.params
        if p["dt"] > p["fail_above"]:
            raise SimulationError(
                f"blew up at step 17: kinetic energy is inf (dt = {p['dt']})", step=17, quantity="kinetic energy"
            )
        rng = np.random.default_rng([p["seed"], int(round(p["dt"] * 1e6))])  # skin: same noise, more cost
        x = p["x0"] + p["a"] * p["dt"] ** p["p"] + rng.normal(0.0, p["sigma"])
        drift = 0.5 * p["dt"] ** 2 + rng.normal(0.0, 1e-5)
        err = p["sigma"] if p["report_error"] else None
        cost = 1.0 / p["dt"] * (1 + (p["skin"] - 0.3) ** 2) * (self.backend_options.get("threads") or 1)
        perf = {
            "production": {"wall_seconds_per_time_unit": cost, "particle_steps_per_second": 1e6, "wall_seconds": cost}
        }
        return frame.RunData(meta={"x": x, "err": err, "drift": drift}, performance=perf)

    @classmethod
    def analyse(cls, params, data):
        m = data.meta
        return {"x": Result(m["x"], m["err"], "u"), "drift": Result(m["drift"], 1e-5, "u/tau")}


class _Plugin:
    @frame.hookimpl
    def register_scenes(self, register):
        register(BiasScene)


@pytest.fixture(scope="module", autouse=True)
def synthetic():
    name = frame.register_plugin(_Plugin(), name="synthetic-tradeoff")
    yield
    frame.unregister_plugin(name)


def test_replicate_and_welch_statistics():
    m, e, dof, eb, er = replicate_statistics([1.0, 1.2, 0.8, 1.0], [0.1] * 4)
    assert m == pytest.approx(1.0) and dof == 3
    assert e == pytest.approx(np.std([1.0, 1.2, 0.8, 1.0], ddof=1) / 2) and eb == pytest.approx(0.05)
    m, e, dof, _, _ = replicate_statistics([1.0], [0.3])
    assert e == 0.3 and dof == math.inf
    assert math.isnan(replicate_statistics([1.0], [None])[1])
    # equal errors and dof: Welch gives twice the dof; an exact partner leaves the dof unchanged
    assert welch_dof(1.0, 4, 1.0, 4) == pytest.approx(8)
    assert welch_dof(1.0, 4, 0.0, math.inf) == pytest.approx(4)
    assert two_sided(0.95, math.inf) == pytest.approx(1.959964, rel=1e-5)


def test_extrapolation_recovers_order_and_limit():
    rng = np.random.default_rng(3)
    x = np.array(DTS + [0.12])
    y = 2.0 + 5.0 * x**2 + rng.normal(0, 1e-4, len(x))
    fit = fit_extrapolation(x, y, np.full(len(x), 1e-4))
    assert abs(fit["p"] - 2) < 3 * fit["p_error"] + 0.05
    assert abs(fit["v0"] - 2.0) < 3 * fit["v0_error"]
    fixed = fit_extrapolation(x, y, np.full(len(x), 1e-4), order=2)
    assert fixed["v0"] == pytest.approx(2.0, abs=3 * fixed["v0_error"]) and fixed["v0_error"] < fit["v0_error"]
    with pytest.raises(ValidationError, match="three"):
        fit_extrapolation(x[:2], y[:2])


def test_pareto_front():
    on = pareto_front([1, 2, 3, 4, 5], [5, 3, 4, 1, 1])
    assert on.tolist() == [True, True, False, True, False]


def test_report_recovers_order_flags_bias_and_decides(tmp_path):
    """Bias 10 dt^2 against noise 1e-3: every dt >= 0.02 is significantly off dt -> 0; the
    extrapolation recovers p = 2 and x0; with a 1 % tolerance the cheapest qualifying setting is
    dt = 0.02 (bias 0.004 + bound < 0.01), not dt = 0.04 (bias 0.016)."""
    doc = run_tradeoff(
        "synthetic.bias", "dt", DTS + [0.12], out=str(tmp_path), reference="extrapolate", tolerance={"x": "0.01"}
    )
    ref = doc["references"]["x"]
    assert abs(ref["fit"]["p"] - 2) < max(3 * ref["fit"]["p_error"], 0.1)
    assert abs(ref["value"] - 1.0) < 3 * ref["error"] + 1e-4
    rows = {r["value"]: r for r in doc["rows"]}
    for dt in (0.04, 0.08, 0.12):
        assert rows[dt]["significant_x"] is True
        assert rows[dt]["deviation_x"] == pytest.approx(10 * dt**2, abs=5e-3)
    d = doc["decision"]
    assert d["cheapest"] == "dt=0.02" and d["speedup"] == pytest.approx(2.0)
    assert d["cost_saved_fraction"] == pytest.approx(0.5)
    # the declared analytic reference of the drift is 0, so its deviation is the value itself
    assert doc["references"]["drift"]["kind"].startswith("analytic")
    assert rows[0.08]["deviation_drift"] == pytest.approx(0.5 * 0.08**2, abs=1e-4)
    for f in ("json", "csv", "md", "png"):
        assert (tmp_path / f"tradeoff.{f}").stat().st_size > 100
    md = (tmp_path / "tradeoff.md").read_text()
    assert "cheapest setting `dt=0.02`" in md and "fit v0 + a·x^p: p = " in md
    json.loads((tmp_path / "tradeoff.json").read_text())


def test_false_alarm_rate_near_nominal():
    """No bias (a = 0): each non-reference point's deviation from the most accurate run is pure
    noise; over 150 reports x 3 points the flag rate is the nominal 5 % within its binomial error
    (sd 1 %), and a real bias of 5 sigma-combined is flagged nearly always."""
    flags = []
    for seed in range(150):
        doc = run_tradeoff("synthetic.bias", "dt", DTS, out=None, overrides={"a": 0.0, "seed": seed})
        flags += [r["significant_x"] for r in doc["rows"] if r["value"] != 0.01]
    rate = np.mean(flags)
    assert 0.05 - 0.03 < rate < 0.05 + 0.03, rate
    hits = []
    for seed in range(30):
        # bias at dt = 0.08 with a = 1.1: 1.1 * 0.0064 = 7e-3 = 5 x sqrt(2) x 1e-3
        doc = run_tradeoff("synthetic.bias", "dt", [0.01, 0.08], out=None, overrides={"a": 1.1, "seed": seed})
        hits.append(doc["rows"][1]["significant_x"])
    assert np.mean(hits) > 0.9


def test_seeds_give_replicate_errors_and_t_statistics():
    """Without own error bars (report_error false), K = 4 replicates give the error s/sqrt(K)
    with 3 dof; the point's error scatters around sigma/2."""
    doc = run_tradeoff(
        "synthetic.bias",
        "dt",
        [0.01, 0.02],
        out=None,
        seeds=4,
        overrides={"a": 0.0, "report_error": False, "sigma": 0.01},
    )
    r = doc["rows"][1]
    assert r["x_dof"] == 3 and len(r["x_replicates"]) == 4
    assert 0.1 * 0.005 < r["x_error"] < 4 * 0.005
    assert r["deviation_x_error"] == pytest.approx(math.hypot(r["x_error"], doc["rows"][0]["x_error"]))
    with pytest.raises(ValidationError, match="seed"):
        run_tradeoff("lj.fluid", "dt", [0.001, 0.002], out=None, seeds=0)


def test_grid_pareto_failed_points_and_refusals(tmp_path):
    doc = run_tradeoff(
        "synthetic.bias",
        grid={"dt": [0.01, 0.02, 0.04], "skin": [0.3, 0.6]},
        out=str(tmp_path),
        overrides={"fail_above": 0.03},
        tolerance={"x": 0.01},
    )
    assert len(doc["rows"]) == 6 and doc["most_accurate_label"] == "dt=0.01,skin=0.3"
    failed = [r for r in doc["rows"] if "failed" in r]
    assert len(failed) == 2 and all("blew up" in r["failed"] and r["failed_step"] == 17 for r in failed)
    # skin 0.6 costs more at the same bias: never on the front; dt=0.02, skin=0.3 is the pick
    for r in doc["rows"]:
        if "failed" not in r and r["knobs"]["skin"] == 0.6:
            assert r["pareto_x"] is False
    assert doc["decision"]["cheapest"] == "dt=0.02,skin=0.3"
    with pytest.raises(ValidationError, match="its knobs: dt, skin"):
        run_tradeoff("synthetic.bias", "x0", [1, 2], out=None)
    with pytest.raises(ValidationError, match="not a trade-off metric"):
        run_tradeoff("synthetic.bias", "dt", DTS, out=None, tolerance={"y": 0.1})
    with pytest.raises(ValidationError, match="absolute tolerance"):
        run_tradeoff("synthetic.bias", "dt", DTS, out=None, tolerance={"drift": 0.1})
    with pytest.raises(ValidationError, match="one numeric knob"):
        run_tradeoff("synthetic.bias", grid={"dt": DTS, "skin": [0.3, 0.6]}, out=None, reference="extrapolate")


def test_none_qualifies_when_noise_exceeds_tolerance():
    doc = run_tradeoff(
        "synthetic.bias", "dt", DTS, out=None, overrides={"a": 0.0, "sigma": 0.05}, tolerance={"x": 0.01}
    )
    assert doc["decision"]["cheapest"] is None and "error bars are too large" in doc["decision"]["reason"]


def test_cli_tradeoff_prints_decision(tmp_path, capsys):
    from frame.cli import main

    assert (
        main(
            [
                "tradeoff",
                "synthetic.bias",
                "--knob",
                "dt=0.01,0.02,0.04,0.08",
                "--tolerance",
                "x=0.01",
                "--tolerance",
                "drift=abs:1e-3",
                "--reference",
                "extrapolate",
                "--order",
                "2",
                "--out",
                str(tmp_path / "t"),
                "--quiet",
            ]
        )
        == 0
    )
    out = capsys.readouterr().out
    assert "**Decision**" in out and "cheapest setting `dt=0.02`" in out
    assert main(["show", "synthetic.bias"]) == 0
    assert "trade-off knobs (most accurate end): dt (smallest), skin (smallest)" in capsys.readouterr().out


def test_reanalyse_decides_again_without_running(tmp_path, capsys, monkeypatch):
    """A stored report re-analysed with another tolerance gives the decision a fresh run with
    that tolerance gives, and runs no scene."""
    from frame.cli import main
    from frame.tradeoff import reanalyse

    out = tmp_path / "r"
    first = run_tradeoff("synthetic.bias", "dt", DTS, out=str(out), tolerance={"x": 0.01})
    fresh = run_tradeoff("synthetic.bias", "dt", DTS, out=None, tolerance={"x": 0.05})
    monkeypatch.setattr(BiasScene, "simulate", lambda *a: (_ for _ in ()).throw(AssertionError("ran")))
    again = reanalyse(str(out), tolerance={"x": 0.05})
    assert first["decision"]["cheapest"] == "dt=0.02"
    assert again["decision"]["cheapest"] == fresh["decision"]["cheapest"] == "dt=0.04"
    assert [r.get("significant_x") for r in again["rows"]] == [r.get("significant_x") for r in fresh["rows"]]
    assert any("nothing was re-run" in n for n in again["notes"])
    assert main(["tradeoff", "synthetic.bias", "--from", str(out), "--tolerance", "x=0.2", "--quiet"]) == 0
    assert "cheapest setting `dt=0.08`" in capsys.readouterr().out
    assert main(["tradeoff", "lj.fluid", "--from", str(out)]) == 2


def test_dt_scan_holds_the_simulated_time_fixed():
    """A dt knob scales the declared step counts by dt0/dt (dt0 = the base dt, 0.01 here):
    every point simulates n_steps x dt = 10 time units; --fixed-steps keeps them."""
    doc = run_tradeoff("synthetic.bias", "dt", [0.005, 0.01, 0.04], out=None, overrides={"n_steps": 1000})
    assert [r["steps"]["n_steps"] for r in doc["rows"]] == [2000, 1000, 250]
    assert any("simulates the same time" in n for n in doc["notes"])
    doc = run_tradeoff("synthetic.bias", "dt", [0.005, 0.04], out=None, fixed_time=False)
    assert all("steps" not in r for r in doc["rows"])


def test_replicates_never_beat_the_runs_own_error():
    """A quantised measure that repeats exactly keeps its stated resolution as its error."""
    m, e, dof, eb, er = replicate_statistics([0.40, 0.40, 0.40], [0.02, 0.02, 0.02])
    assert er < 1e-15 and e == pytest.approx(0.02 / math.sqrt(3)) and dof == math.inf


def test_a_backend_knob_reaches_each_point_as_a_backend_option(tmp_path, capsys):
    """A declared backend knob (``tradeoff_backend_knobs``) is no scene parameter: each point
    passes it to its backend (the synthetic cost scales with ``threads``, the value does not
    change), the report holds it among the knobs, ``frame show`` names it, and the command
    line types it as a backend option."""
    from frame.cli import main

    doc = run_tradeoff("synthetic.bias", "threads", ["1", "2"], out=None, overrides={"a": 0.0})
    one, two = doc["rows"]
    assert (one["knobs"], two["knobs"]) == ({"threads": 1}, {"threads": 2})
    assert two["cost"] == pytest.approx(2 * one["cost"]) and two["x"] == one["x"]
    assert doc["most_accurate_label"] == "threads=1"
    assert main(["tradeoff", "synthetic.bias", "--knob", "threads=1,2", "--quiet", "--out", str(tmp_path)]) == 0
    assert json.loads((tmp_path / "threads=2" / "run.json").read_text())["backend_options"] == {"threads": 2}
    capsys.readouterr()
    assert main(["show", "synthetic.bias"]) == 0
    assert "threads (smallest, backend option)" in capsys.readouterr().out
