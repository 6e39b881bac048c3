"""The labels file schema: per scene the best gains, their cost and the search history."""

from __future__ import annotations

import numpy as np

from cfplan.core.labels import LabelRecord
from cfplan.storage.records import LABELS_KIND, LABELS_SCHEMA, SceneDerivedFile


def label_datasets(rec: LabelRecord) -> tuple[dict[str, np.ndarray], dict]:
    """Datasets and attributes of this record's group in labels.h5."""
    datasets = {
        "gains": rec.gains,
        "cost": np.float64(rec.cost),
        "success": np.bool_(rec.success),
        "history_gains": rec.history_gains,
        "history_cost": rec.history_cost,
        "history_success": rec.history_success,
    }
    attrs = {
        "index": rec.index,
        "default_cost": rec.default_cost,
        "default_success": rec.default_success,
        "gp_fallbacks": rec.gp_fallbacks,
        "search_seconds": rec.search_seconds,
        "rollout_seconds": rec.rollout_seconds,
    }
    return datasets, attrs


class LabelsFile(SceneDerivedFile):
    """A labels.h5 opened for reading."""

    KIND, SCHEMA, MADE = LABELS_KIND, LABELS_SCHEMA, "labelled from"

    def read(self, index: int) -> LabelRecord:
        g = self.reader.group(index)
        return LabelRecord(
            index=index,
            gains=g["gains"][()],
            cost=float(g["cost"][()]),
            success=bool(g["success"][()]),
            history_gains=g["history_gains"][()],
            history_cost=g["history_cost"][()],
            history_success=g["history_success"][()],
            default_cost=float(g.attrs["default_cost"]),
            default_success=bool(g.attrs["default_success"]),
            gp_fallbacks=int(g.attrs["gp_fallbacks"]),
            search_seconds=float(g.attrs.get("search_seconds", 0.0)),
            rollout_seconds=float(g.attrs.get("rollout_seconds", 0.0)),
        )
