"""The neutral contract between the physics and everything that runs it (the role Reference-FMUs'
``include/model.h`` plays): sampled-data units and their variables (:mod:`.unit`), the registry
of the units that plug in through entry points (:mod:`.registry`) and every flexrobot error
(:mod:`.errors`).

``plant/``, ``controllers/``, ``fmus/`` and the engines import it; it imports none of them.
"""

from .errors import *  # noqa: F401,F403 - the error tree is part of the contract
from .errors import __all__ as _errors
from .registry import Registration, catalogue, check_parameters, declaration, unit_class, units
from .unit import STEP_ERRORS, Unit, Variable, VarInfo, variable_infos, xml_value

__all__ = [*_errors, "Registration", "STEP_ERRORS", "Unit", "VarInfo", "Variable", "catalogue", "check_parameters",
           "declaration", "unit_class", "units", "variable_infos", "xml_value"]
