"""The labels file schema: per scene the best gains, their cost and the search history."""

from __future__ import annotations

import numpy as np

from cfplan.core.labels import LabelRecord
from cfplan.errors import StoreError
from cfplan.planner.gains import N_GAINS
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
        where = f"{self.path} scene {index}"
        for name in ("gains", "cost", "success", "history_gains", "history_cost"):
            if name not in g:
                raise StoreError(f"{where} lacks the dataset '{name}': the file is damaged")
        rec = LabelRecord(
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
        _check_label(rec, where)
        return rec


def _check_label(rec: LabelRecord, where: str) -> None:
    """StoreError unless the gains are 36 positive finite numbers (each evaluation too) and
    the costs finite: labels are an input to train and evaluate."""
    gains = np.asarray(rec.gains)
    history = np.asarray(rec.history_gains)
    n = len(history)
    if gains.shape != (N_GAINS,) or history.ndim != 2 or history.shape[1:] != (N_GAINS,):
        raise StoreError(
            f"{where}: labels hold {N_GAINS} gains per vector, got shapes {gains.shape} and "
            f"{history.shape}"
        )
    if np.asarray(rec.history_cost).shape != (n,) or np.asarray(rec.history_success).shape != (n,):
        raise StoreError(f"{where}: the history's costs and outcomes do not match its gains")
    for what, a in (("gains", gains), ("history gains", history)):
        if not np.isfinite(a).all() or (a.size and a.min() < 0):
            raise StoreError(f"{where}: the {what} must be finite numbers >= 0")
    if not np.isfinite(rec.cost) or not np.isfinite(rec.history_cost).all():
        raise StoreError(f"{where}: the costs must be finite numbers")
