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


def test_a_metric_the_files_version_did_not_have_reads_as_nan(tmp_path):
    """results.h5 written before tick_first existed: the report still reads it."""
    import h5py

    path = tmp_path / "results.h5"
    with ResultsWriter(path, ["closed-loop"], {"config": "x"}) as writer:
        writer.write(0, {"closed-loop": {key: 1.0 for key in METRICS}}, {"family": "bin"})
    with h5py.File(path, "r+") as f:
        name = next(n for n in f if isinstance(f[n], h5py.Group) and "closed-loop" in f[n])
        del f[name]["closed-loop/tick_first"]
    back = read_results(path)["closed-loop"]
    assert np.isnan(back["tick_first"]).all() and back["J"].tolist() == [1.0]
