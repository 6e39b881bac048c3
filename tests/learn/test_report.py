"""The validation tables a training run prints."""

from cfplan.learn.report import GROUP_ORDER, TrainReport, format_metrics


def test_a_critic_reports_its_pick_against_the_others():
    text = format_metrics(
        {
            "n_val": 20,
            "pick_success": 0.9,
            "default_success": 0.8,
            "random_success": 0.7,
            "best_success": 0.95,
        }
    )
    assert (
        "20 scenes" in text and "critic's pick succeeds 90%" in text and "default gains 80%" in text
    )


def test_a_regressor_reports_mse_and_r2_per_method():
    row = {g: {"mse": 0.5, "r2": 0.25} for g in GROUP_ORDER}
    methods = ("model", "mean label", "default gains")
    text = format_metrics({"n_val": 3, **{m: row for m in methods}})
    lines = text.splitlines()
    assert "validation (3 scenes)" in lines[0] and len(lines) >= 3
    assert [line.split()[0] for line in lines[2:5]] == ["model", "mean", "default"]
    assert "k_r 0.500/0.500" in lines[-1]


def test_no_metrics_say_so():
    assert format_metrics({}) == "no validation metrics"
    assert TrainReport(0, -1, 1.0).is_main
