"""Every exception flexrobot raises, in one tree (as python-control's ``exception.py``).

::

    FlexrobotError                      base of all of them
    ├── UserError                       a user's mistake: the command line prints one ``error:``
    │   │                               line and exits with status 2
    │   ├── ScenarioError (ValueError)  a scenario, sweep or SSP file, or an override, is invalid:
    │   │                               every problem, each naming the file, the key and the reason
    │   ├── FMUError (ValueError)       a file is not an FMU the master can run
    │   ├── ResultsError (ValueError)   a results folder lacks what a command needs (a file,
    │   │                               the recorded variables), named with the folder
    │   └── UsageError                  a command-line argument is wrong
    ├── UnitError                       raised by a sampled-data unit (plant, controllers)
    │   ├── ParameterError (ValueError) a parameter has an invalid value
    │   └── StepError (ArithmeticError) a step could not be taken (non-finite input, divergence)
    ├── IntegrationError (ArithmeticError)  the plant's integration failed over a step
    ├── CosimError                      the master could not go on
    │   └── ComponentError              a component failed: names it, the time and the reason
    ├── BuildError (RuntimeError)       the FMUs could not be built
    ├── RegistryError (RuntimeError)    an installed package registers a unit wrongly
    └── FlexrobotWarning (UserWarning)  base of flexrobot's warnings
        └── SSPWarning                  something of a scenario that other tools will not see

Anything that is not a :class:`UserError` reaching the command line is a bug or a failure of the
machine: it prints a short internal-error line and exits with status 1 (``--debug``: the
traceback).
"""

from __future__ import annotations


class FlexrobotError(Exception):
    """Base of every flexrobot error."""


class UserError(FlexrobotError):
    """A user's mistake (bad input), as opposed to a failure of the software or the machine."""


class ScenarioError(UserError, ValueError):
    """A scenario (or sweep, or SSP) is invalid; ``problems`` lists every problem found, each
    naming the key and the reason; ``source`` is the file (or ``<scenario>``)."""

    def __init__(self, source: str, problems: list[str]):
        self.source, self.problems = str(source), list(problems)
        lines = "\n".join(f"{self.source}: {p}" for p in self.problems)
        super().__init__(lines if len(self.problems) == 1 else f"{len(self.problems)} problems:\n{lines}")


class FMUError(UserError, ValueError):
    """The file is not a usable FMI 2.0 Co-Simulation FMU."""


class ResultsError(UserError, ValueError):
    """A results folder cannot serve the command: a file is missing or unreadable, or the
    recorded variables it needs are absent (the message names the folder and what is missing)."""


class UsageError(UserError):
    """A command-line argument is wrong."""


class UnitError(FlexrobotError):
    """Base of the errors a sampled-data unit raises."""


class ParameterError(UnitError, ValueError):
    """A parameter or input of a unit has an unknown name or an invalid value; ``parameter`` is
    the variable's name where one variable is to blame."""

    def __init__(self, message: str, parameter: str | None = None):
        super().__init__(message)
        self.parameter = parameter


class StepError(UnitError, ArithmeticError):
    """A step could not be taken (non-finite input, diverging integration)."""


class IntegrationError(FlexrobotError, ArithmeticError):
    """The plant's integration failed over a communication step (non-finite state, step limit)."""


class CosimError(FlexrobotError):
    """The master could not go on."""


class ComponentError(CosimError):
    """A component failed: the message names it and the time."""

    def __init__(self, component: str, t: float, reason: str):
        super().__init__(f"{component} at t = {t:.6g} s: {reason}")
        self.component, self.time, self.reason = component, t, reason


class BuildError(FlexrobotError, RuntimeError):
    """The FMUs could not be built."""


class RegistryError(FlexrobotError, RuntimeError):
    """An installed package registers a unit wrongly (contract/registry.py)."""


class FlexrobotWarning(FlexrobotError, UserWarning):
    """Base of flexrobot's warnings (``warnings.warn(..., FlexrobotWarning)``)."""


class SSPWarning(FlexrobotWarning):
    """Something of the scenario that other tools will not see in the SSP."""


__all__ = ["BuildError", "ComponentError", "CosimError", "FMUError", "FlexrobotError",
           "FlexrobotWarning", "IntegrationError", "ParameterError", "RegistryError", "ResultsError",
           "SSPWarning", "ScenarioError", "StepError", "UnitError", "UsageError", "UserError"]
