"""Case 3: a curve whose tangent angle runs from -90 to 0 deg, tracked with PID gains
scheduled by the tangent angle, without and with the neural compensator (Figs. 8-9).

Choices where the paper is silent (all in :class:`~dualaxis.experiments.Settings`):

* The curve is a quarter circle (:func:`dualaxis.io.design.arc_scenario`) of radius
  ``arc_radius`` (50 mm) at constant feed ``arc_feed`` (10 mm/s), starting at rest at the
  origin heading in -Y and turning counter-clockwise until it heads in +X, then dwelling.
  A feed sweep shows how the contour error scales with speed.
* The PID gains come from our Case 1 schedule, interpolated at the reference's tangent
  angle (:meth:`dualaxis.tuning.GainSchedule.gains_at`: linear in angle of log gain). A
  node where an axis was not commanded (X at -90 deg, Y at 0 deg) has no meaningful gains
  for that axis when the fitness only asks it to hold (``fitness.uncommanded = "hold"``);
  they are then replaced by the gains of the nearest node where the axis was commanded
  (:func:`commanded_schedule`). With ``"step"`` (the default) they were tuned on a step.
* The network is our Case 2 design (tuned at 15 deg with its own PID gains), used as is.
* "Contour error ... while the moving displacement on X axis (Y axis) is fixed" (Fig. 9)
  is read as: the same motion with one axis commanded to hold its start position — the
  reference is the curve's Y (X) coordinate alone, the tangent angle and so the gain
  schedule and Eq. 1 are the curve's (:func:`one_axis_reference`).

Both contour errors are reported: Eq. 1 with the tangent angle (the tangent-line
estimate the compensator acts on) and the true distance to the nearest point of the path.
"""

from __future__ import annotations

import math
import time

import numpy as np

from ..contour import Path
from ..io.design import arc_scenario
from ..io.jsonio import to_jsonable
from ..metrics import contour_stats
from ..scenarios import Reference
from ..simulation import simulate
from ..stability import certify
from .case1 import xy_system
from .common import (
    CaseResult,
    Claim,
    FigureItem,
    Progress,
    Settings,
    Table,
    _no_progress,
    fmt,
)
from .paper import CASE3_CONTOUR_UM

__all__ = [
    "commanded_schedule",
    "curve",
    "one_axis_reference",
    "run_case3",
    "track",
]


def commanded_schedule(schedule, commanded: np.ndarray):
    """A copy of ``schedule`` in which each axis's gains at nodes where that axis was not
    commanded (``commanded[i, axis]`` False) are those of the nearest commanded node."""
    from ..tuning import GainSchedule

    g = np.array(schedule.gains, float)
    a = np.asarray(schedule.angles_deg, float)
    cmd = np.asarray(commanded, bool)
    for axis, cols in ((0, slice(0, 3)), (1, slice(3, 6))):
        ok = np.flatnonzero(cmd[:, axis])
        if ok.size == 0:
            continue
        for i in np.flatnonzero(~cmd[:, axis]):
            j = ok[np.argmin(np.abs(a[ok] - a[i]))]
            g[i, cols] = g[j, cols]
    return GainSchedule(
        angles_deg=a,
        gains=g,
        fitness=np.asarray(schedule.fitness, float),
        spec_met=np.asarray(schedule.spec_met, bool),
        compensator=np.asarray(schedule.compensator),
        meta={**dict(schedule.meta), "uncommanded_axes": "gains of the nearest commanded node"},
    )


def curve(settings: Settings, feed: float | None = None):
    """The Case 3 curve: a quarter circle, tangent from -90 to 0 deg."""
    return arc_scenario(
        radius=settings.arc_radius,
        feed=settings.arc_feed if feed is None else feed,
        start_tangent_deg=-90.0,
        end_tangent_deg=0.0,
        dwell=settings.arc_dwell,
    )


def one_axis_reference(scenario, fixed: str, sample_time: float) -> tuple[Reference, Path]:
    """The curve's motion with axis ``fixed`` (``"x"`` or ``"y"``) commanded to hold its
    start position; the tangent angle is the curve's. Returns the reference and its path
    (a segment along the moving axis)."""
    ref = scenario.sample(sample_time)
    x = np.full_like(ref.x, ref.x[0]) if fixed == "x" else ref.x.copy()
    y = np.full_like(ref.y, ref.y[0]) if fixed == "y" else ref.y.copy()
    return Reference(t=ref.t, x=x, y=y, theta=ref.theta.copy()), Path.from_points(x, y)


def track(system, params: np.ndarray, reference: Reference, schedule, path: Path) -> dict:
    """Simulate one design on a reference with scheduled gains; contour errors in m.

    Returns ``result`` (the :class:`~dualaxis.simulation.SimulationResult`), ``true`` (the
    nearest-point distance per sample) and ``eq1_max``, ``eq1_rms``, ``true_max``,
    ``true_rms`` (m; RMS time-weighted, as :func:`dualaxis.metrics.contour_stats`).
    """
    gains = schedule.gains_at(reference.theta)
    p = np.asarray(params, float).copy()
    p[:6] = gains[0]
    r = simulate(system, p, reference, scheduled_gains=gains)
    true = path.distance(r.x[0], r.y[0])
    e1 = contour_stats(r.t, r.contour_error[0])
    tr = contour_stats(r.t, true)
    return {
        "result": r,
        "true": true,
        "eq1_max": float(e1["max"]),
        "eq1_rms": float(e1["rms"]),
        "true_max": float(tr["max"]),
        "true_rms": float(tr["rms"]),
    }


def _feed_at(feeds, values, level) -> float | None:
    """Feed at which ``values`` (increasing with feed, roughly) cross ``level`` (log-log
    interpolation); None if they never do within the sweep."""
    f, v = np.asarray(feeds, float), np.asarray(values, float)
    above = v > level
    if not np.any(above):
        return math.inf
    i = int(np.argmax(above))
    if i == 0:
        return None
    lf = np.interp(math.log(level), np.log(v[i - 1 : i + 1]), np.log(f[i - 1 : i + 1]))
    return float(math.exp(lf))


def run_case3(
    settings: Settings,
    progress: Progress = _no_progress,
    *,
    schedule,
    commanded: np.ndarray,
    neural_system,
    neural_params: np.ndarray,
    alt: tuple | None = None,
) -> CaseResult:
    """Run Case 3 with our Case 1 ``schedule`` (and its ``commanded`` flags ``(n, 2)``) and
    our Case 2 network (``neural_system``, its full parameter vector ``neural_params``);
    ``alt``: optionally a second ``(system, params)`` network (tuned with the project's
    fitness), reported beside it."""
    t0 = time.perf_counter()
    h = settings.sample_time
    # Gains of an axis that the tuning move did not command are meaningful only when the
    # fitness scored that axis on its own step; otherwise take the nearest commanded node's.
    if settings.fitness.uncommanded == "hold":
        sched = commanded_schedule(schedule, commanded)
    else:
        sched = schedule
    none_sys = xy_system(settings.form, h)
    nn_sys = neural_system
    p_none = np.zeros(6)
    p_nn = np.asarray(neural_params, float)
    designs = {"without": (none_sys, p_none), "with neural": (nn_sys, p_nn)}
    if alt is not None:
        designs[ALT] = (alt[0], np.asarray(alt[1], float))
    total = len(designs) * (3 + len(settings.feed_sweep))
    step = [0]

    def tick():
        step[0] += 1
        progress("Case 3: curve tracking", step[0], total)

    progress("Case 3: curve tracking", 0, total)
    sc = curve(settings)
    ref = sc.sample(h)
    runs: dict[str, dict[str, dict]] = {"curve": {}, "x_fixed": {}, "y_fixed": {}}
    for k, (system, p) in designs.items():
        runs["curve"][k] = track(system, p, ref, sched, sc.path)
        tick()
        for fixed in ("x", "y"):
            r1, path1 = one_axis_reference(sc, fixed, h)
            runs[f"{fixed}_fixed"][k] = track(system, p, r1, sched, path1)
            tick()
    sweep = []
    for f in settings.feed_sweep:
        scf = curve(settings, f)
        reff = scf.sample(h)
        row = {"feed": f}
        for k, (system, p) in designs.items():
            t = track(system, p, reff, sched, scf.path)
            row[k] = {m: t[m] for m in ("eq1_max", "eq1_rms", "true_max", "true_rms")}
            tick()
        sweep.append(row)

    cert = _certify_along(settings, sched, nn_sys, p_nn)
    if alt is not None:
        cert += [{**r, "network": ALT} for r in _certify_along(settings, sched, *designs[ALT])]
    out = CaseResult(key="case3", title="Case 3 — curve tracking with scheduled gains (Figs. 8-9)")
    out.tables += [_table_runs(runs), _table_sweep(sweep), _table_cert(cert)]
    out.claims += _claims(settings, runs, sweep)
    out.figures += _figures(settings, sc, ref, runs, sweep, sched)
    out.text += _text(settings, runs, cert)
    out.data = to_jsonable(
        {
            "curve": sc.as_dict(),
            "schedule": sched.to_dict(),
            "runs": {
                case: {
                    k: {m: v[m] for m in ("eq1_max", "eq1_rms", "true_max", "true_rms")}
                    for k, v in d.items()
                }
                for case, d in runs.items()
            },
            "feed_sweep": sweep,
            "certificate": cert,
        }
    )
    out.run_time = time.perf_counter() - t0
    return out


#: Label of the network tuned with the project's fitness.
ALT = "with neural (project fitness)"


def _certify_along(settings, sched, nn_sys, p_nn) -> list[dict]:
    """Certificates of the neural design at tangent angles along the curve (frozen gains)."""
    rows = []
    for a in np.linspace(-90.0, 0.0, 7):
        th = math.radians(a)
        p = p_nn.copy()
        p[:6] = sched.gains_at(th)
        c = certify(nn_sys, p, th)
        rows.append(
            {
                "network": "with neural",
                "angle_deg": float(a),
                "nominal_stable": bool(c.nominal_stable[0]),
                "g1": float(c.g1[0]),
                "g2": float(c.g2[0]),
                "g3": float(c.g3[0]),
                "paper_certified": bool(c.paper_certified[0]),
                "loop_gain": float(c.loop_gain[0]),
                "loop_certified": bool(c.loop_certified[0]),
            }
        )
    return rows


def _um(v):
    return None if v is None else v * 1e6


def _table_runs(runs) -> Table:
    rows = []
    labels = {"curve": "curve", "x_fixed": "X fixed (Y moves)", "y_fixed": "Y fixed (X moves)"}
    for case, d in runs.items():
        for k, v in d.items():
            rows.append(
                [
                    labels[case],
                    k,
                    _um(v["eq1_max"]),
                    _um(v["eq1_rms"]),
                    _um(v["true_max"]),
                    _um(v["true_rms"]),
                    CASE3_CONTOUR_UM["curve" if case == "curve" else case]
                    if k == "with neural"
                    else None,
                ]
            )
    return Table(
        name="case3_contour_errors",
        title="Case 3 contour errors (µm): Eq. 1 (tangent-line) and true (nearest point of the path)",
        columns=[
            "motion",
            "compensator",
            "eq1_max_um",
            "eq1_rms_um",
            "true_max_um",
            "true_rms_um",
            "paper_max_um",
        ],
        rows=rows,
    )


def _table_sweep(sweep) -> Table:
    keys = [k for k in ("without", "with neural", ALT) if k in sweep[0]]
    rows = [
        [r["feed"] * 1e3, *(_um(r[k][m]) for k in keys for m in ("eq1_max", "true_max"))]
        for r in sweep
    ]
    short = {"without": "without", "with neural": "neural", ALT: "neural_project_fitness"}
    return Table(
        name="case3_feed_sweep",
        title="Case 3 maximum contour error against feed (µm)",
        columns=["feed_mm_s"]
        + [f"{short[k]}_{m}_um" for k in keys for m in ("eq1_max", "true_max")],
        rows=rows,
    )


def _table_cert(cert) -> Table:
    return Table(
        name="case3_certificate",
        title="Stability certificate of the neural design with the scheduled gains, frozen at tangent angles",
        columns=list(cert[0].keys()),
        rows=[list(r.values()) for r in cert],
        note="A frozen-angle check: the gains and the angle vary along the curve, which the "
        "certificate (for fixed gains) does not cover.",
    )


def _claims(settings, runs, sweep) -> list[Claim]:
    where = (
        f"radius {settings.arc_radius * 1e3:g} mm, feed {settings.arc_feed * 1e3:g} mm/s "
        f"(the paper prints neither)"
    )
    c = runs["curve"]
    nn, no = c["with neural"], c["without"]
    feeds = [r["feed"] for r in sweep]
    f13 = _feed_at(feeds, [r["with neural"]["true_max"] for r in sweep], 13e-6)
    if f13 is None:
        f13_txt = f"it exceeds 13 µm at every feed of the sweep (from {feeds[0] * 1e3:g} mm/s)"
    elif math.isinf(f13):
        f13_txt = (
            f"it stays below 13 µm at every feed of the sweep (up to {feeds[-1] * 1e3:g} mm/s)"
        )
    else:
        f13_txt = f"it reaches 13 µm at a feed of about {f13 * 1e3:.3g} mm/s"
    claims = [
        Claim(
            id="case3.max_contour_error",
            claim="With the neural compensator the maximum contour error on the -90°→0° curve is 13 µm (Fig. 8).",
            paper=CASE3_CONTOUR_UM["curve"],
            ours={
                "eq1_max_um": nn["eq1_max"] * 1e6,
                "true_max_um": nn["true_max"] * 1e6,
                "curve": where,
                "feed_for_13um_mm_s": None if f13 is None or math.isinf(f13) else f13 * 1e3,
                "true_max_um_project_fitness": c[ALT]["true_max"] * 1e6 if ALT in c else None,
            },
            verdict="not reproducible from the printed data",
            reason=f"The error scales with the curve's size and speed, which are not printed; at {where} "
            f"ours is {fmt(nn['true_max'] * 1e6)} µm (true) / {fmt(nn['eq1_max'] * 1e6)} µm (Eq. 1), and {f13_txt}.",
        )
    ]
    ratio = nn["true_max"] / no["true_max"] if no["true_max"] > 0 else math.nan
    alt_ratio = c[ALT]["true_max"] / no["true_max"] if ALT in c and no["true_max"] > 0 else None
    alt_txt = (
        ""
        if alt_ratio is None
        else f"; the network tuned with the project's fitness gives {fmt(alt_ratio)} times"
    )
    claims.append(
        Claim(
            id="case3.improvement",
            claim="The neural compensator significantly improves curve tracking (Fig. 8).",
            paper="significant improvement",
            ours={
                "true_max_um_without": no["true_max"] * 1e6,
                "true_max_um_with": nn["true_max"] * 1e6,
                "eq1_max_um_without": no["eq1_max"] * 1e6,
                "eq1_max_um_with": nn["eq1_max"] * 1e6,
                "ratio_true_max": ratio,
                "ratio_true_max_project_fitness": alt_ratio,
            },
            verdict="reproduced" if ratio <= 0.9 else "not reproduced",
            reason=f"With the Case 2 network (paper's fitness) the true maximum contour error is "
            f"{fmt(ratio)} times the uncompensated one{alt_txt} (we call at least a 10 % reduction "
            "an improvement).",
        )
    )
    for case, label in (("x_fixed", "X"), ("y_fixed", "Y")):
        v = runs[case]["with neural"]
        w = runs[case]["without"]
        claims.append(
            Claim(
                id=f"case3.{case}",
                claim=f"With the {label} displacement fixed the contour error with the neural compensator "
                f"is below {CASE3_CONTOUR_UM[case]:g} µm (Fig. 9).",
                paper=CASE3_CONTOUR_UM[case],
                ours={
                    "eq1_max_um_with": v["eq1_max"] * 1e6,
                    "eq1_max_um_without": w["eq1_max"] * 1e6,
                    "true_max_um_with": v["true_max"] * 1e6,
                    "true_max_um_without": w["true_max"] * 1e6,
                    "eq1_max_um_project_fitness": runs[case][ALT]["eq1_max"] * 1e6
                    if ALT in runs[case]
                    else None,
                },
                verdict="not reproducible from the printed data",
                reason=f"Neither the curve's size and speed nor what 'fixed' means is printed; reading it as "
                f"{label} commanded to hold on our curve, Eq. 1 gives {fmt(v['eq1_max'] * 1e6)} µm with "
                f"and {fmt(w['eq1_max'] * 1e6)} µm without the compensator.",
            )
        )
    return claims


def _text(settings, runs, cert) -> list[str]:
    c = runs["curve"]
    main = [r for r in cert if r["network"] == "with neural"]
    ok = all(r["paper_certified"] for r in main)
    ok_loop = all(r["loop_certified"] for r in main)
    return [
        f"Curve: quarter circle of radius {settings.arc_radius * 1e3:g} mm from (0, 0), tangent −90° → 0°, "
        f"feed {settings.arc_feed * 1e3:g} mm/s, then {settings.arc_dwell:g} s at rest; sampled at "
        f"{1 / settings.sample_time:g} Hz; PID gains scheduled by the tangent angle from our Case 1 table.",
        f"Without the compensator the maximum contour error is {fmt(c['without']['true_max'] * 1e6)} µm "
        f"(true) and {fmt(c['without']['eq1_max'] * 1e6)} µm (Eq. 1); with our Case 2 network "
        f"{fmt(c['with neural']['true_max'] * 1e6)} µm and {fmt(c['with neural']['eq1_max'] * 1e6)} µm.",
        "One-axis-fixed variants (Fig. 9): the reference moves only one axis and holds the other, with "
        "the tangent angle (and so the gain schedule and Eq. 1) of the full curve. Without a compensator "
        "the held axis does not move at all, so its only source of error is the compensator itself.",
        f"The neural design is certified by g1–g3 at {'all' if ok else 'not all'} and by the direct loop "
        f"gain at {'all' if ok_loop else 'not all'} of the frozen tangent angles checked.",
    ]


def _styles(runs) -> list[tuple[str, str]]:
    some = next(iter(runs.values()))
    return [(k, s) for k, s in (("without", "--"), ("with neural", "-"), (ALT, ":")) if k in some]


def _figures(settings, sc, ref, runs, sweep, sched) -> list[FigureItem]:
    from .plotting import new_figure

    figs = []
    c = runs["curve"]
    fig, axes = new_figure(1, 3, size=(15, 4.3))
    ax = axes[0][0]
    ax.plot(ref.x * 1e3, ref.y * 1e3, "k-", lw=2.5, alpha=0.3, label="desired")
    for k, style in _styles(runs):
        r = c[k]["result"]
        ax.plot(r.x[0] * 1e3, r.y[0] * 1e3, style, lw=1, label=f"actual, {k}")
    ax.set_xlabel("X (mm)")
    ax.set_ylabel("Y (mm)")
    ax.set_aspect("equal", adjustable="datalim")
    ax.set_title("(a) path")
    ax.legend(fontsize=7)
    for col, (key, label) in enumerate(
        (("true", "true contour error (µm)"), ("eq1", "Eq. 1 contour error |ε| (µm)")), start=1
    ):
        ax = axes[0][col]
        for k, style in _styles(runs):
            r = c[k]["result"]
            y = c[k]["true"] if key == "true" else np.abs(r.contour_error[0])
            ax.plot(r.t, y * 1e6, style, label=k)
        ax.axhline(CASE3_CONTOUR_UM["curve"], color="C3", ls=":", lw=1, label="paper: 13 µm")
        ax.set_xlabel("time (s)")
        ax.set_ylabel(label)
        ax.set_title(f"({'abc'[col]}) {label.split(' (')[0]}")
        ax.grid(True, alpha=0.3)
        ax.legend(fontsize=7)
    figs.append(
        FigureItem(
            "case3_fig8_curve_tracking",
            "Fig. 8: curve tracking, tangent angle −90° → 0°, scheduled PID gains, without and with the neural compensator",
            fig,
            f"Radius {settings.arc_radius * 1e3:g} mm, feed {settings.arc_feed * 1e3:g} mm/s. Compare with the paper's Fig. 8.",
        )
    )

    fig, axes = new_figure(1, 2, size=(11, 4))
    for col, (case, title, lim) in enumerate(
        (("x_fixed", "(a) X fixed, Y moves", 3.3), ("y_fixed", "(b) Y fixed, X moves", 5.0))
    ):
        ax = axes[0][col]
        for k, style in _styles(runs):
            r = runs[case][k]["result"]
            ax.plot(r.t, r.contour_error[0] * 1e6, style, label=k)
        ax.axhline(lim, color="C3", ls=":", lw=1, label=f"paper: {lim:g} µm")
        ax.axhline(-lim, color="C3", ls=":", lw=1)
        ax.set_xlabel("time (s)")
        ax.set_ylabel("Eq. 1 contour error ε (µm)")
        ax.set_title(title)
        ax.grid(True, alpha=0.3)
        ax.legend(fontsize=7)
    figs.append(
        FigureItem(
            "case3_fig9_one_axis_fixed",
            "Fig. 9: contour error with one axis held, the other following the curve's coordinate",
            fig,
            "Compare with the paper's Fig. 9 (a), (b).",
        )
    )

    if len(sweep) > 1:
        fig, axes = new_figure(1, 1, size=(6.5, 4.3))
        ax = axes[0][0]
        f = np.array([r["feed"] for r in sweep]) * 1e3
        for k, style in _styles(runs):
            ax.loglog(f, [r[k]["true_max"] * 1e6 for r in sweep], style + "o", label=f"{k}, true")
            ax.loglog(f, [r[k]["eq1_max"] * 1e6 for r in sweep], style + "x", label=f"{k}, Eq. 1")
        ax.axhline(13.0, color="C3", ls=":", label="paper: 13 µm")
        ax.set_xlabel("feed (mm/s)")
        ax.set_ylabel("maximum contour error (µm)")
        ax.grid(True, which="both", alpha=0.3)
        ax.legend(fontsize=7)
        figs.append(
            FigureItem(
                "case3_feed_sweep",
                "Maximum contour error on the Case 3 curve against feed",
                fig,
                f"Radius {settings.arc_radius * 1e3:g} mm.",
            )
        )

    fig, axes = new_figure(1, 2, size=(11, 3.8))
    th = np.linspace(-90, 0, 181)
    g = sched.gains_at(np.radians(th))
    for col, (nm, cols) in enumerate((("X", range(0, 3)), ("Y", range(3, 6)))):
        ax = axes[0][col]
        for j, lab in zip(cols, ("kp", "ki", "kd"), strict=True):
            ax.semilogy(th, g[:, j], label=lab)
        ax.set_xlabel("tangent angle θ (deg)")
        ax.set_ylabel(f"{nm}-axis gain (V/m, V/(m·s), V·s/m)")
        ax.set_title(f"({'ab'[col]}) {nm} axis")
        ax.grid(True, which="both", alpha=0.3)
        ax.legend(fontsize=7)
    figs.append(
        FigureItem(
            "case3_schedule",
            "Scheduled PID gains along the curve (interpolated from our Case 1 table)",
            fig,
        )
    )
    return figs
