"""The rig file's ``lab`` section: defaults for a run's audit trail."""

from __future__ import annotations

from rig.files.schema import Model


class Lab(Model):
    """Defaults for a run's audit trail (``rig run --operator/--sample`` win over them)."""

    operator: str = ""
    sample: str = ""
