"""The public names of ``import dualaxis as da``, each written once (see ``__init__.py``).

``from .module import Name as Name`` is the typing idiom for a re-export, which type
checkers read; lazy_loader reads the same lines to load each name on first use.
"""

from .axis_elements import ZPETC as ZPETC
from .axis_elements import AxisElement as AxisElement
from .axis_elements import Feedforward as Feedforward
from .axis_elements import FrictionFeedforward as FrictionFeedforward
from .axis_elements import FrictionModelFeedforward as FrictionModelFeedforward
from .axis_elements import ModelInverse as ModelInverse
from .axis_elements import ReversalPulse as ReversalPulse
from .compensators import Compensator as Compensator
from .compensators import NeuralCompensator as NeuralCompensator
from .compensators import NoCompensator as NoCompensator
from .compensators import PIDCompensator as PIDCompensator
from .compensators import VariableGainCompensator as VariableGainCompensator
from .compensators import make_compensator as make_compensator
from .compensators import register as register
from .contour_tests.run import (
    contour_test as contour_test,
)
from .core.errors import (
    DesignError as DesignError,
)
from .core.executor import ExecutorSpec as ExecutorSpec
from .core.executor import open_executor as open_executor
from .elements.controllers import (
    PIDStructure as PIDStructure,
)
from .elements.plants import (
    Plant as Plant,
)
from .elements.structural_mode import StructuralMode as StructuralMode
from .io.design import load_design as load_design
from .io.design import save_design as save_design
from .machine.design import (
    Design as Design,
)
from .machine.system import (
    DualAxisSystem as DualAxisSystem,
)
from .references.paths import Arc as Arc
from .references.paths import BSplineCurve as BSplineCurve
from .references.paths import Line as Line
from .references.paths import Lissajous as Lissajous
from .references.paths import Path as Path
from .references.paths import PathScenario as PathScenario
from .references.paths import SCurveProfile as SCurveProfile
from .references.paths import TrapezoidalProfile as TrapezoidalProfile
from .references.paths import circle as circle
from .references.paths import contour_errors as contour_errors
from .references.paths import corner as corner
from .references.paths import diamond as diamond
from .references.paths import read_gcode as read_gcode
from .references.paths import square as square
from .references.scenarios import StepScenario as StepScenario
from .references.scenarios import TrajectoryScenario as TrajectoryScenario
from .simulation import SimulationResult as SimulationResult
from .simulation import simulate as simulate
from .simulation import simulate_metrics as simulate_metrics
from .simulation.metrics import Metrics as Metrics
from .simulation.metrics import response_metrics as response_metrics
from .simulation.metrics import step_info as step_info
from .stability import Certificate as Certificate
from .stability import certify as certify
from .stability import hinf_norm as hinf_norm
from .stability import nominal_stability as nominal_stability
from .stability.margins import AxisMargins as AxisMargins
from .stability.margins import MarginLimits as MarginLimits
from .stability.margins import axis_margins as axis_margins
from .tuning import AngleResult as AngleResult
from .tuning import GainSchedule as GainSchedule
from .tuning import TuneResult as TuneResult
from .tuning import TuningProblem as TuningProblem
from .tuning import default_bounds as default_bounds
from .tuning import tune as tune
from .tuning import tune_schedule as tune_schedule
from .tuning.comparison import compare as compare
from .tuning.evaluation import Evaluation as Evaluation
from .tuning.evaluation import certify_design as certify_design
from .tuning.evaluation import evaluate as evaluate
from .tuning.fitness import Fitness as Fitness
from .tuning.fitness import Specification as Specification
from .tuning.montecarlo import robustness_study as robustness_study
from .tuning.multiseed import run_seeds as run_seeds
from .tuning.outer_loop import robust_outer_loop as robust_outer_loop
from .tuning.pareto_request import ParetoRequest as ParetoRequest
from .tuning.pipeline import BaselineComparison as BaselineComparison
from .tuning.pipeline import tune_with_baseline as tune_with_baseline
from .tuning.request import ScheduleRequest as ScheduleRequest
from .tuning.request import TuneRequest as TuneRequest
from .tuning.robust_objective import RobustObjective as RobustObjective

__version__: str
