"""The funnel: every controller's status per layer, with the reason."""

from __future__ import annotations

from typing import Any

from fastapi import APIRouter

from app.analysis.funnel import sim_layer, study_layer
from app.analysis.screening import published_screening
from app.api.deps import CurrentExperimenter, SessionDep, SettingsDep
from app.controllers.registry import study_variants
from app.db import export
from app.db.studies import list_studies

router = APIRouter(prefix="/funnel", tags=["funnel"])


@router.get("")
def read_funnel(db: SessionDep, settings: SettingsDep, _user: CurrentExperimenter) -> dict[str, Any]:
    """sim: the latest screening result (the server's, else the shipped controllers'); vr, exo: the
    points and preferences of the studies of that layer."""
    path, screening = published_screening(settings.DATA_DIR) or (None, None)
    layers: dict[str, Any] = {"sim": sim_layer(screening, study_variants())}
    for layer in ("vr", "exo"):
        points, comparisons = [], []
        for study in list_studies(db):
            if study.layer == layer:
                points += export.points(db, study.id)
                comparisons += export.comparisons(db, study.id)
        layers[layer] = study_layer(points, comparisons)
    return {"screening_source": str(path) if path else None, "layers": layers}
