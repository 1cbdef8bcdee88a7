"""The robustness Monte Carlo (dualaxis.tuning.montecarlo): each sample's figures equal an
independent run of that machine alone, the same bits for any executor and worker count,
the registered certificates counted, the one-at-a-time tornado's machines."""

from __future__ import annotations

import dataclasses
from pathlib import Path

import numpy as np
import pytest

from dualaxis.core.errors import DesignError
from dualaxis.core.executor import ExecutorSpec, open_executor
from dualaxis.io.design import load_design
from dualaxis.machine.uncertainty import FACTOR_NAMES, perturbed
from dualaxis.simulation import metrics_compiled, simulate, simulate_metrics
from dualaxis.stability.certificate import certify
from dualaxis.tuning.contour_objective import ContourObjective
from dualaxis.tuning.fitness import CERTIFICATES, Fitness
from dualaxis.tuning.montecarlo import (
    CHUNK,
    SAMPLE_CERTIFICATES,
    factor_extremes,
    robustness_study,
)

EXAMPLES = Path(__file__).resolve().parents[2] / "examples"
N = 10
SMALL = 4  # chunks of 4 samples: three, the last short
#: The quick certificates (robustness's default): the LMIs of "all" cost seconds per
#: sample, so one short study checks those.
QUICK = ("paper", "loop", "frozen")


@pytest.fixture(scope="module")
def design():
    d = load_design(EXAMPLES / "xy-pid-step-tuned.toml")
    return dataclasses.replace(d, scenario=dataclasses.replace(d.scenario, duration=0.3))


@pytest.fixture(scope="module")
def serial(design):
    return robustness_study(design, N, 4, chunk=SMALL, certificates=QUICK)


def _same(a, b) -> None:
    assert a.result.figures.keys() == b.result.figures.keys()
    for k, v in a.result.figures.items():
        assert np.array_equal(v, b.result.figures[k], equal_nan=True), k
    assert np.array_equal(a.result.stable, b.result.stable)
    assert {k: v.tolist() for k, v in a.certified.items()} == {
        k: v.tolist() for k, v in b.certified.items()
    }
    assert a.tornado == b.tornado and a.result.nominal.keys() == b.result.nominal.keys()


def test_each_sample_is_its_machine_run_alone(design, serial):
    res = serial.result
    assert set(res.figures) >= {"contour_max", "settling_x", "peak_command"}
    f = res.samples.factors
    for i in (0, SMALL - 1, SMALL, N - 1):  # two chunks, both ends
        s = perturbed(design.system, f[i])
        m = metrics_compiled(s, design.params_2d, design.scenario)
        assert res.figures["contour_max"][i] == float(m.contour["max"][0])
        assert res.figures["settling_y"][i] == float(m.y.settling_time[0])
        # peak command against the numpy reference simulator
        ref = simulate(s, design.params_2d, design.scenario, engine="numpy")
        peak = max(np.max(np.abs(ref.u_x)), np.max(np.abs(ref.u_y)))
        assert res.figures["peak_command"][i] == pytest.approx(peak, rel=1e-9)
    m0 = metrics_compiled(design.system, design.params_2d, design.scenario)
    assert res.nominal["contour_max"] == float(m0.contour["max"][0])
    w = res.worst_index()
    if res.stable.all():
        assert res.figures["contour_max"][w] == res.figures["contour_max"].max()


def test_every_registered_certificate_is_counted(design, serial):
    # Every registered certificate but local (its verdict needs each sample's test runs),
    # on one sample (an LMI costs seconds on the flexible table).
    full = robustness_study(design, 1, 4, certificates=("all",))
    assert tuple(full.certified) == SAMPLE_CERTIFICATES
    assert set(CERTIFICATES) - set(SAMPLE_CERTIFICATES) == {"local"}
    f = full.result.samples.factors
    for i in (0,):
        s = perturbed(design.system, f[i])
        cert = certify(s, design.params_2d, np.atleast_1d(design.scenario.theta), lmi=True)
        for name in SAMPLE_CERTIFICATES:
            want = bool(Fitness(certificate=name).certified(cert)[0])
            assert bool(full.certified[name][i]) == want, name
    assert tuple(serial.certified) == QUICK
    frac = serial.fraction_certified()
    assert all(0.0 <= v <= 1.0 for v in frac.values())
    one = robustness_study(design, 3, 4, certificates=("frozen",))
    assert tuple(one.certified) == ("frozen",)
    assert one.certified["frozen"].tolist() == serial.certified["frozen"][:3].tolist()
    with pytest.raises(DesignError, match="unknown certificate"):
        robustness_study(design, 3, 4, certificates=("magic",))


def test_tornado_machines_are_one_factor_at_its_ends(design, serial):
    u = design.uncertainty_set()
    ext = factor_extremes(u)
    assert set(ext) == set(serial.tornado) and "gain_x" in ext
    lo, hi = ext["pole_x"]
    i = FACTOR_NAMES.index("pole_x")
    assert lo[i] == pytest.approx(1 - u.pole - u.mismatch + u.pole * u.mismatch)
    assert hi[i] == pytest.approx((1 + u.pole) * (1 + u.mismatch))
    others = [j for j in range(8) if j != i]
    assert np.all(lo[others] == 1.0)
    # The delay and the encoder keep the machine's own (NaN: not scaled); the mode
    # factors, not varied by this set, stay at their nominal 1.
    rest = {name: lo[j] for j, name in enumerate(FACTOR_NAMES) if j >= 8}
    assert np.isnan(rest["delay"]) and np.isnan(rest["encoder_resolution"])
    assert all(v == 1.0 for k, v in rest.items() if k.startswith("mode_"))
    m = metrics_compiled(perturbed(design.system, hi), design.params_2d, design.scenario)
    assert serial.tornado["pole_x"][1] == float(m.contour["max"][0])


def test_same_bits_for_any_chunk_size_and_local_worker_count(design, serial):
    _same(serial, robustness_study(design, N, 4, chunk=CHUNK, certificates=QUICK))  # one chunk
    # Without certificates here: a fresh worker's first certify costs ~3 s, and the
    # certificates' bits are a per-machine function like the figures.
    bare = robustness_study(design, N, 4, chunk=SMALL, certificates=())
    with open_executor(ExecutorSpec("local", 2)) as ex:
        two = robustness_study(design, N, 4, executor=ex, chunk=SMALL, certificates=())
    _same(bare, two)
    assert {k: v[0] for k, v in bare.result.figures.items()} == {
        k: v[0] for k, v in serial.result.figures.items()
    }


def test_same_bits_on_a_dask_cluster(design, serial, dask_cluster):
    spec = ExecutorSpec("dask", scheduler=dask_cluster.scheduler_address)
    done = []
    with open_executor(spec) as ex:
        on_dask = robustness_study(
            design,
            N,
            4,
            executor=ex,
            progress=lambda d, n: done.append(d),
            chunk=SMALL,
            certificates=(),
        )
    _same(robustness_study(design, N, 4, chunk=SMALL, certificates=()), on_dask)
    assert sorted(done)[-1] == N


def test_circle_runs_the_path_stage_over_the_machines(design):
    obj = ContourObjective.from_tests(["circle"], feed=2.0 / 60.0, radius=0.005)
    st = robustness_study(design, 3, 1, objective=obj, certificates=())
    res = st.result
    assert st.test == "circle" and st.certified == {}
    assert set(res.figures) >= {"contour_max", "spike_height", "circular_error", "peak_command"}
    h = design.system.sample_time
    for i in range(3):
        s = perturbed(design.system, res.samples.factors[i])
        peaks = []
        for r in obj.runs:  # one machine alone, each run
            m = simulate_metrics(
                s, design.params_2d, r.scenario, path=r.scenario.path, window=r.window(h)
            )
            peaks.append(float(m.path.max_abs[0]))
        assert res.figures["contour_max"][i] == max(peaks)
        if res.stable[i]:
            assert 0.0 < res.figures["spike_height"][i] < np.inf
            assert 0.0 < res.figures["peak_command"][i] <= 10.0 + 1e-9  # the +-10 V drive


def test_a_test_the_design_cannot_run_is_refused(design):
    obj = ContourObjective.from_tests(["circle", "corner"], feed=0.05, radius=0.002)
    with pytest.raises(DesignError, match="one contour test at a time"):
        robustness_study(design, 2, 0, objective=obj)
    short = ContourObjective.from_tests(["circle"], feed=2.0 / 60.0, radius=0.005, overrun_deg=10)
    with pytest.raises(DesignError, match="a full 360 deg turn"):  # not NaN samples
        robustness_study(design, 2, 0, objective=short, certificates=())
