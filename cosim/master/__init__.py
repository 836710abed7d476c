"""The master: phases, wiring and value exchange (:mod:`.execution`), the algorithms behind one
interface (:mod:`.algorithms`: Gauss-Seidel, Jacobi, iterated), the order of the components and
what closes a loop (:mod:`.coupling`), the delay each connection sees (:mod:`.delays`), and the
observers of a run (:mod:`.observers`)."""

from .algorithms import ALGORITHMS, Algorithm, GaussSeidel, Iterated, Jacobi, make_algorithm
from .coupling import Connection, StepPlan, connect_by_name, initialization_order, plan_order, step_order
from .delays import coupling_report, host_delays
from .execution import INITIALIZATIONS, Component, Master, RunResult
from .observers import Events, Observer, Progress, RealTime, Recorder, Recording

__all__ = ["ALGORITHMS", "Algorithm", "Component", "Connection", "Events", "GaussSeidel",
           "INITIALIZATIONS", "Iterated", "Jacobi", "Master", "Observer", "Progress", "RealTime", "Recorder",
           "Recording", "RunResult", "StepPlan", "connect_by_name", "coupling_report", "host_delays",
           "initialization_order", "make_algorithm", "plan_order", "step_order"]
