"""``prompt``: a line of text for the operator; the drive stays at 0 V until confirmed.

    - prompt: Set the micrometer to 0.26 mm, then confirm.
"""

from __future__ import annotations

from rig.files.schema import Model
from rig.files.yamlfile import FileError, key_path
from rig.planning.plan import Segment
from rig.planning.steps.base import StepType
from rig.run.programs import PromptProgram


class PromptStep(Model):
    text: str


class Prompt(StepType):
    name = "prompt"
    model = PromptStep
    body_is_text = True

    def parse(self, body, doc, loc):
        if not isinstance(body, str) or not body.strip():
            why = "a prompt is a line of text for the operator"
            if isinstance(body, bool):
                why += (" (YAML reads a bare yes, no, on, off, true or false as a truth value: "
                        "put the text in quotes)")
            raise FileError(doc.path, [(doc.line_of((*loc, self.name)),
                                        key_path((*loc, self.name)), why)])
        return PromptStep(text=body)

    def segments(self, step, ctx):
        return [Segment(PromptProgram(step.text), "prompt", 0.0, record=False)]

    def predicts_response(self) -> bool:
        return False

    def summary(self, step, lo, hi) -> str:
        return step.text
