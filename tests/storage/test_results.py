"""results.h5: named metrics per scene and method, written whole."""

import numpy as np

from cfplan.storage.results import METRICS, ResultsWriter, read_families, read_results


def test_round_trip_by_name(tmp_path):
    path = tmp_path / "results.h5"
    names = ["default", "best fixed", "rrt-connect"]
    rows = {}
    with ResultsWriter(path, names, {"config": "x"}) as writer:
        for k in range(3):
            runs = {m: {key: float(k * 10 + i) for key in METRICS} for i, m in enumerate(names)}
            writer.write(k, runs, {"index": k, "family": ["shelf", "bin", "shelf"][k]})
            rows[k] = runs
    back = read_results(path)
    assert list(back) == names
    for m_i, m in enumerate(names):
        np.testing.assert_array_equal(back[m]["J"], [k * 10 + m_i for k in range(3)])
        assert set(back[m]) == set(METRICS)
    assert read_families(path).tolist() == ["shelf", "bin", "shelf"]
