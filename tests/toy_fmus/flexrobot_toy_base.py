"""Shared base of the toy FMUs of tests/test_master.py (bundled, byte-identical, in each one).

``FEEDTHROUGH`` maps an output to the inputs it depends on within a step; every other output gets
``dependencies=""`` in the model description (no direct feedthrough), which is what the master
reads to tell a sampler from a state component. State lives on the instance, never in globals.
"""
from pythonfmu import Fmi2Causality, Fmi2Slave, Fmi2Variability, Real


class FlexrobotToyBase(Fmi2Slave):
    FEEDTHROUGH: dict = {}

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

    def to_xml(self, model_options=dict()):
        root = super().to_xml(model_options)
        names = [v.name for v in self.vars.values()]
        index = {n: i + 1 for i, n in enumerate(names)}
        outputs = root.find("ModelStructure/Outputs")
        for unknown in ([] if outputs is None else outputs):
            name = names[int(unknown.get("index")) - 1]
            unknown.set("dependencies", " ".join(str(index[i]) for i in self.FEEDTHROUGH.get(name, ())))
        return root
