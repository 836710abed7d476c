"""The master algorithm: phases and value exchange (:mod:`.algorithm`), the order and delays of
the connections (:mod:`.coupling`) and the observers of a run (:mod:`.observers`)."""

from .algorithm import INITIALIZATIONS, Component, Master, RunResult
from .coupling import (ALGORITHMS, Connection, StepPlan, connect_by_name, coupling_report,
                       host_delays, initialization_order, plan_order, step_order)
from .observers import Events, Observer, Progress, Recorder, Recording

__all__ = ["ALGORITHMS", "Component", "Connection", "Events", "INITIALIZATIONS", "Master",
           "Observer", "Progress", "Recorder", "Recording", "RunResult", "StepPlan",
           "connect_by_name", "coupling_report", "host_delays", "initialization_order", "plan_order", "step_order"]
