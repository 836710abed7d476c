"""Shared base of the toy FMUs of tests/test_master.py (bundled, byte-identical, in each one).

``FEEDTHROUGH`` maps an output to the inputs it depends on within a step; every other output gets
``dependencies=""`` in the model description (no direct feedthrough), which is what the master
reads to tell a sampler from a state component. ``FEEDTHROUGH = None`` declares no dependencies
at all, as many third-party FMUs do: every output then counts as depending on every input.
State lives on the instance, never in globals; ``STATE`` names the attributes that evolve, saved
and restored whole by the FMU state functions.
"""
import copy

from pythonfmu import Boolean, Fmi2Causality, Fmi2Slave, Fmi2Variability, Integer, Real, String

_DISCRETE = {"Integer": Integer, "Boolean": Boolean, "String": String}


class FlexrobotToyBase(Fmi2Slave):
    FEEDTHROUGH: dict | None = {}
    STATE: tuple = ()

    def _param(self, name, description=""):
        self.register_variable(Real(name, causality=Fmi2Causality.parameter,
                                    variability=Fmi2Variability.fixed, description=description))

    def _input(self, name, description=""):
        self.register_variable(Real(name, causality=Fmi2Causality.input,
                                    variability=Fmi2Variability.continuous, description=description))

    def _output(self, name, description="", getter=None):
        self.register_variable(Real(name, causality=Fmi2Causality.output,
                                    variability=Fmi2Variability.continuous, description=description,
                                    getter=getter))

    def _typed(self, type_, name, causality, getter=None):
        """An Integer, Boolean or String variable (discrete, as fmpy requires)."""
        self.register_variable(_DISCRETE[type_](name, causality=getattr(Fmi2Causality, causality),
                                                variability=Fmi2Variability.discrete, getter=getter))

    def _get_fmu_state(self):
        return {name: copy.deepcopy(getattr(self, name)) for name in self.STATE}

    def _set_fmu_state(self, state):
        for name, value in state.items():
            setattr(self, name, copy.deepcopy(value))

    def to_xml(self, model_options=dict()):
        root = super().to_xml(model_options)
        names = [v.name for v in self.vars.values()]
        index = {n: i + 1 for i, n in enumerate(names)}
        outputs = root.find("ModelStructure/Outputs")
        for unknown in ([] if outputs is None else outputs):
            name = names[int(unknown.get("index")) - 1]
            if self.FEEDTHROUGH is None:
                unknown.attrib.pop("dependencies", None)
                unknown.attrib.pop("dependenciesKind", None)
            else:
                unknown.set("dependencies", " ".join(str(index[i]) for i in self.FEEDTHROUGH.get(name, ())))
        return root
