"""Options written once and shared by the commands, each with one meaning everywhere:
the design argument, ``--json``, the specification and certificate, the optimiser and its
budget, the loop without a design file, and the contour tests. ``--angle`` is always the
step (line) angle θ; ``--corner-angle`` is a corner test's included angle.

The rules behind the values (defaults, checks, what they build) are the library's
(:mod:`dualaxis.tuning.request`): a command parses its options into a request."""

from __future__ import annotations

from pathlib import Path
from typing import TYPE_CHECKING, Annotated

import typer

from dualaxis.core.errors import DesignError

if TYPE_CHECKING:  # the library is imported when a command runs, not for --help
    from dualaxis.tuning.request import FitnessRequest, Search
    from dualaxis.tuning.robust_request import RobustRequest

__all__ = [
    "AccelOpt",
    "AggregateOpt",
    "AngleOpt",
    "CertificateOpt",
    "CompensatorOpt",
    "ContourScaleOpt",
    "CornerAngleOpt",
    "CornersOpt",
    "DesignArg",
    "EvaluationsOpt",
    "FigureOpt",
    "FormOpt",
    "GenerationsOpt",
    "JsonOpt",
    "KvMaxOpt",
    "MaxKsOpt",
    "MaxMsOpt",
    "MaxMtOpt",
    "MinDiskOpt",
    "MinGmOpt",
    "MinPmOpt",
    "OffspringOpt",
    "OptimizerOpt",
    "OverrunOpt",
    "PaperFitnessOpt",
    "ParentsOpt",
    "PlatformOpt",
    "PopsizeOpt",
    "RadiusOpt",
    "SampleTimeOpt",
    "SeedOpt",
    "SizeOpt",
    "SpecOvershoot",
    "SpecRise",
    "SpecSSE",
    "SpecSettle",
    "StepConstraintsOpt",
    "TestsOpt",
    "fitness_request",
    "output_dir",
    "robust_request",
    "search",
]

DesignArg = Annotated[Path, typer.Argument(help="TOML design file.", show_default=False)]
JsonOpt = Annotated[bool, typer.Option("--json", help="Print one JSON object instead of tables.")]
SpecRise = Annotated[
    str,
    typer.Option(
        "--spec-rise-time",
        metavar="<time>",
        help="Specification: rise time limit, s (or e.g. '800 ms').",
    ),
]
SpecSettle = Annotated[
    str,
    typer.Option(
        "--spec-settling-time",
        metavar="<time>",
        help="Specification: 2 % settling time limit, s (or '1.5 s').",
    ),
]
SpecOvershoot = Annotated[
    float, typer.Option("--spec-overshoot", help="Specification: overshoot limit, %.")
]
SpecSSE = Annotated[
    float | None,
    typer.Option(
        "--spec-steady-state-error",
        help="Specification: 'zero' steady-state error, fraction of the step (default: "
        "the platform's, 2 encoder counts on a realistic one, else 1e-3).",
        show_default=False,
    ),
]
PlatformOpt = Annotated[
    str,
    typer.Option(
        help="Platform preset without a design file: paper-xy (realistic, SI, +-10 V "
        "drive, 160 Hz mode) | paper-xy-rigid (the same, rigid axes) | paper-xy-ideal "
        "(the paper as printed) | watch-polisher-ideal | watch-polisher."
    ),
]
CertificateOpt = Annotated[
    str,
    typer.Option(
        help="Certificate a tuned candidate must pass: paper (g1, g2, g3 < 1, Eqs. 15-19) | "
        "loop (the direct loop gain < 1, less conservative) | frozen (exact frozen-heading "
        "verdict of the loop as simulated, delay included) | lmi (common Lyapunov function: "
        "a proof for any heading sequence) | sector (circle criterion with the network's tanh "
        "units; the LMI for a linear compensator) | local (lmi / sector, and the drive limit "
        "locally: the tests never saturate a command, so the proof holds as simulated, with "
        "the unsaturated invariant ellipsoid about them)."
    ),
]
PaperFitnessOpt = Annotated[
    bool,
    typer.Option(
        "--paper-fitness",
        help="Eqs. 21-23 as printed: no contour-error term, certificate only as the Eq. 22 penalty.",
    ),
]

# ----------------------------------------------------------------- optimiser and budget
OptimizerOpt = Annotated[
    str,
    typer.Option(
        help="cmaes (IPOP-CMA-ES, the default) | ep (the paper's evolutionary programming)."
    ),
]
SeedOpt = Annotated[
    int,
    typer.Option(
        help="Seed of every random draw; the same seed repeats the run (a schedule derives "
        "one per angle)."
    ),
]
GenerationsOpt = Annotated[
    int | None,
    typer.Option(help="Maximum generations per run (default: 25 for ep, unlimited for cmaes)."),
]
EvaluationsOpt = Annotated[
    int | None,
    typer.Option(
        help="Maximum evaluated candidates per run (default: 17,500 for cmaes, the paper's "
        "EP budget)."
    ),
]
ParentsOpt = Annotated[int | None, typer.Option(help="EP parents ω_p (paper: 100).")]
OffspringOpt = Annotated[int | None, typer.Option(help="EP offspring per parent l (paper: 7).")]
PopsizeOpt = Annotated[int | None, typer.Option(help="CMA-ES population size.")]

# ----------------------------------------------------------------- the loop and the step
AngleOpt = Annotated[
    str | None,
    typer.Option(
        metavar="<angle>",
        help="Step (line) angle θ, degrees, or e.g. '0.5 rad' (default 15, or the design's).",
    ),
]
CompensatorOpt = Annotated[
    str | None,
    typer.Option(
        help="none | pid | neural | variable-gain (default: the design's, else neural). "
        "pid is the PD cross-coupling controller; integral action needs a design file "
        "with ki and --certificate loop. variable-gain: Koren & Lo's, gains on the path's "
        "curvature."
    ),
]
FormOpt = Annotated[
    str | None,
    typer.Option(
        help="PID form without a design file: parallel | pi-d | i-pd (default: i-pd on a "
        "realistic platform, parallel on an idealised one and with --test)."
    ),
]
SampleTimeOpt = Annotated[
    str | None,
    typer.Option(
        metavar="<time>",
        help="Controller sample time without a design file, s, or e.g. '0.5 ms' (default: "
        "the platform's).",
    ),
]

# ----------------------------------------------------------------- contour tests
TestsOpt = Annotated[
    list[str] | None,
    typer.Option(
        "--test",
        help="Tune on a contour test instead of the step: circle (ISO 230-4, cw and "
        "ccw) | corner | square | diamond | freeform; repeat for several.",
        show_default=False,
    ),
]
RadiusOpt = Annotated[str, typer.Option(help="Circle radius (50mm, 0.05).")]
FeedOpt = Annotated[str, typer.Option(help="Feed (2m/min, 30mm/s, SI m/s).")]
AccelOpt = Annotated[str, typer.Option(help="Path acceleration (0.5m/s^2).")]
SizeOpt = Annotated[
    str | None,
    typer.Option(
        help="Corner leg, square/diamond side (default 20mm), figure-eight width (100mm).",
        show_default=False,
    ),
]
CornerAngleOpt = Annotated[
    float,
    typer.Option(
        "--corner-angle", help="Included angle of the corner test, deg (90: a right angle)."
    ),
]
CornersOpt = Annotated[str, typer.Option(help="blend (Grbl junction deviation) | exact-stop.")]
OverrunOpt = Annotated[float, typer.Option(help="Circle over-run arcs, deg.")]
FigureOpt = Annotated[
    str,
    typer.Option(
        help="--test: the figure of each run scored: max_abs (peak nearest-point contour "
        "error) | range (max - min signed error; a circle's radial range) | rms | iae."
    ),
]
AggregateOpt = Annotated[
    str, typer.Option(help="--test: worst (the largest run's figure) | sum over the runs.")
]
ContourScaleOpt = Annotated[
    str, typer.Option(help="--test: contour error that is one unit of the cost J (10um).")
]
KvMaxOpt = Annotated[
    str | None,
    typer.Option(
        help="--test: cap the PID kp at this position-loop gain Kv (1/s, e.g. 67): the "
        "stiffness the machine's structure allows (default: the sampling ceiling).",
        show_default=False,
    ),
]
StepConstraintsOpt = Annotated[
    bool,
    typer.Option(
        "--step-constraints",
        help="--test: the step specification (--spec-*) is a constraint of the contour tuning.",
    ),
]


def search(
    optimizer: str,
    seed: int,
    generations: int | None,
    evaluations: int | None,
    parents: int | None,
    offspring: int | None,
    popsize: int | None,
) -> Search:
    """The :class:`~dualaxis.tuning.request.Search` of the optimiser options (checked)."""
    from dualaxis.tuning.request import Search

    return Search(optimizer, seed, generations, evaluations, parents, offspring, popsize)


def fitness_request(
    paper_fitness: bool,
    rise: str,
    settle: str,
    overshoot: float,
    sse: float | None,
    certificate: str,
) -> FitnessRequest:
    """The :class:`~dualaxis.tuning.request.FitnessRequest` of ``--paper-fitness``, the
    ``--spec-*`` options and ``--certificate``."""
    from dualaxis.tuning.request import FitnessRequest

    return FitnessRequest(paper_fitness, rise, settle, overshoot, sse, certificate)


def output_dir(text: str) -> Path:
    """The ``--out`` directory as typed; an empty name is refused (``Path("")`` would
    silently mean the current directory)."""
    if not text.strip():
        raise DesignError("--out is empty: give the name of a directory to write")
    return Path(text)


MaxMsOpt = Annotated[
    float | None,
    typer.Option(
        "--max-ms",
        help="Hard constraint: ||S||inf of each axis loop at most this (e.g. 1.6).",
        show_default=False,
    ),
]
MaxMtOpt = Annotated[
    float | None,
    typer.Option(
        "--max-mt",
        help="Hard constraint: ||T||inf of each axis loop at most this.",
        show_default=False,
    ),
]
MaxKsOpt = Annotated[
    float | None,
    typer.Option(
        "--max-ks",
        help="Hard constraint: ||KS||inf (noise to command, V/m) at most this.",
        show_default=False,
    ),
]
MinGmOpt = Annotated[
    float | None,
    typer.Option(
        "--min-gm",
        help="Hard constraint: gain margin of each axis loop (factor, > 1).",
        show_default=False,
    ),
]
MinPmOpt = Annotated[
    float | None,
    typer.Option(
        "--min-pm",
        help="Hard constraint: phase margin of each axis loop (deg).",
        show_default=False,
    ),
]
MinDiskOpt = Annotated[
    float | None,
    typer.Option(
        "--min-disk-margin",
        help="Hard constraint: symmetric disk margin alpha of each axis loop (0-2).",
        show_default=False,
    ),
]


def margin_options(
    max_ms: float | None,
    max_mt: float | None,
    max_ks: float | None,
    min_gm: float | None,
    min_pm: float | None,
    min_disk_margin: float | None,
) -> dict[str, float | None]:
    """The margin-limit options as the requests take them (``None``: not given)."""
    return {
        "max_ms": max_ms,
        "max_mt": max_mt,
        "max_ks": max_ks,
        "min_gm": min_gm,
        "min_pm": min_pm,
        "min_disk_margin": min_disk_margin,
    }


# ----------------------------------------------------------------- robust tuning
RobustOpt = Annotated[
    bool,
    typer.Option(
        "--robust",
        help="Tune over sampled machines of the uncertainty set (the design's "
        "[uncertainty], else the platform preset's) instead of the nominal model alone.",
    ),
]
RobustSamplesOpt = Annotated[
    int | None,
    typer.Option(
        "--samples", help="--robust: training machines M (default 32).", show_default=False
    ),
]
RobustObjectiveOpt = Annotated[
    str | None,
    typer.Option(
        "--objective",
        help="--robust: worst | p90 (default) | mean-std of the cost over the samples.",
        show_default=False,
    ),
]
RobustKOpt = Annotated[
    float | None,
    typer.Option(
        "--k", help="--robust --objective mean-std: mean + k std (default 1).", show_default=False
    ),
]
RacingOpt = Annotated[
    bool,
    typer.Option(
        "--racing",
        help="--robust: score every candidate on M/4 samples first, only the best half on all M.",
    ),
]
OuterLoopOpt = Annotated[
    bool,
    typer.Option(
        "--outer-loop",
        help="--robust: systune's outer loop: add the worst of fresh samples and retune, "
        "until none is markedly worse (--outer-rounds, --outer-samples, --outer-tolerance).",
    ),
]
OuterRoundsOpt = Annotated[int, typer.Option("--outer-rounds", help="--outer-loop: most rounds.")]
OuterSamplesOpt = Annotated[
    int, typer.Option("--outer-samples", help="--outer-loop: fresh machines per round.")
]
OuterToleranceOpt = Annotated[
    float,
    typer.Option(
        "--outer-tolerance",
        help="--outer-loop: a fresh machine worse than the training worst by more than this "
        "fraction is added.",
    ),
]


def robust_request(
    robust: bool,
    samples: int | None,
    objective: str | None,
    k: float | None,
    racing: bool,
    outer_loop: bool,
    outer_rounds: int,
    outer_samples: int,
    outer_tolerance: float,
) -> RobustRequest | None:
    """The :class:`~dualaxis.tuning.robust_request.RobustRequest` of ``--robust`` and its
    options (``None`` without ``--robust``; its options alone are refused)."""
    from dualaxis.tuning.robust_request import RobustRequest

    if not robust:
        if samples is not None or objective is not None or k is not None or racing or outer_loop:
            raise DesignError(
                "--samples, --objective, --k, --racing and --outer-loop apply with --robust"
            )
        return None
    return RobustRequest(
        samples=32 if samples is None else samples,
        objective="p90" if objective is None else objective,
        k=1.0 if k is None else k,
        racing=racing,
        outer_loop=outer_loop,
        outer_rounds=outer_rounds,
        outer_samples=outer_samples,
        outer_tolerance=outer_tolerance,
    )


# ----------------------------------------------------------------- executors
ExecutorOpt = Annotated[
    str,
    typer.Option(
        help="local (this machine's worker processes) | dask (dask.distributed: a "
        "LocalCluster, or --scheduler; pip install 'dualaxis\\[dask]')."
    ),
]
SchedulerOpt = Annotated[
    str | None,
    typer.Option(
        help="--executor dask: join the cluster of this scheduler (tcp://host:8786) "
        "instead of starting a LocalCluster.",
        show_default=False,
    ),
]


if TYPE_CHECKING:
    from dualaxis.core.executor import ExecutorSpec


def executor_spec(executor: str, workers: int, scheduler: str | None) -> ExecutorSpec:
    """The :class:`~dualaxis.core.executor.ExecutorSpec` of the executor options."""
    from dualaxis.core.executor import ExecutorSpec

    return ExecutorSpec(executor, workers, scheduler)
