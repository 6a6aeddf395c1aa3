"""The errors of bad input: a scenario, a command-line value or a design that fails.

`ScenarioError` is bad input refused before any work; its message names the file (or
`bfc-drake <cmd>`) and the field (docs/command_line.md, "Exit codes"). `DesignError` is a controller
design, or an initial posture's inverse kinematics, that failed at build time, with the
fields that caused it (`design_errors.design_error_fields` finds them). Every config
module raises these; this module imports nothing of the package.
"""


def one_line(text) -> str:
    """`text` on one line (an error message in the one-line contract)."""
    return " ".join(str(text).split())


class ScenarioError(ValueError):
    """Bad scenario input. The message names the file and the field."""


# The fields that decide the initial posture (`plant.posture.initial_posture`): the IK's targets.
INITIAL_POSTURE_FIELDS = ("initial.com", "contacts[*].position", "contacts[*].stiffness",
                          "initial.base_rpy_deg", "contacts[*].rpy_deg")


class DesignError(ScenarioError):
    """A controller design (or the initial posture's inverse kinematics) that failed at
    build time, with the fields that caused it."""

    def __init__(self, fields: list[str], message: str):
        super().__init__(message)
        self.fields = list(fields)
        self.message = message

    def with_label(self, label: str, prefix: str | None = None) -> str:
        fields = self.fields if prefix is None else [
            prefix + f.split(".", 1)[1] if f.startswith("stabilizer.") else f for f in self.fields]
        what = "no initial posture" if tuple(self.fields) == INITIAL_POSTURE_FIELDS else \
            "controller design failed"
        return f"{label}: field '{', '.join(fields)}': {what}: {self.message}"
