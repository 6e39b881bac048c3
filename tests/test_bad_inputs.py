"""What a new user may type: every bad input ends as exit 2 with one line on stderr, and no
file that was there before changes (hash before and after). Run in-process (the same
cli.main a shell runs), so the battery stays quick."""

from __future__ import annotations

import functools
import hashlib
import shutil
import sys
from pathlib import Path

import h5py
import numpy as np
import pytest
import yaml

from cfplan import cli
from cfplan.config import config_to_yaml, load_config
from cfplan.label.run import LabelRequest, label_scenes
from cfplan.learn.train import train_model
from cfplan.planner.gains import default_gains
from cfplan.stages.gen_scenes import run as generate_scenes
from cfplan.storage.gains import save_gains_yaml
from cfplan.storage.records import SCENES_KIND, SCENES_SCHEMA, RecordWriter
from tests.conftest import ROOT, SMOKE

EXAMPLES = ROOT / "cfplan" / "assets" / "examples"
FAST = ["--config", str(SMOKE), "--set", "label.optimizer=random"]


@pytest.fixture(scope="module")
def files(tmp_path_factory) -> Path:
    """A folder of real inputs and earlier results: scenes, labels, model, gains, camera,
    depth image, an empty scenes file, a scenes file missing a dataset, an earlier report."""
    d = tmp_path_factory.mktemp("inputs")
    cfg = load_config(SMOKE, ["label.optimizer=random", "label.evals=2", "label.batch=2"])
    generate_scenes(cfg, 3, 5, d / "s.h5")
    label_scenes(LabelRequest(scenes=d / "s.h5", out=d / "l.h5"), cfg)
    train_cfg = load_config(
        SMOKE, ["train.epochs=1", "train.batch=2", "train.successful_only=false"]
    )
    train_model(d / "s.h5", d / "l.h5", d / "m.pt", train_cfg, device="cpu")
    save_gains_yaml(d / "g.yaml", default_gains(cfg.planner), note="gains")
    for name in ("camera_0.yaml", "depth_0.png", "task_0.yaml"):
        shutil.copy(EXAMPLES / name, d / name)
    header = {"config": config_to_yaml(cfg), "root_seed": 0}
    RecordWriter(d / "empty.h5", SCENES_KIND, SCENES_SCHEMA, header).close()
    shutil.copy(d / "s.h5", d / "broken.h5")
    with h5py.File(d / "broken.h5", "a") as f:
        del f["scene_000000/voxels"]
    (d / "report").mkdir()
    code, _, err = invoke(
        "evaluate",
        "--scenes",
        str(d / "s.h5"),
        "--methods",
        "default",
        "--out",
        str(d / "report"),
        "--config",
        str(SMOKE),
    )
    assert code == 0, err
    (d / "a_folder").mkdir()
    _hostile_files(d)
    _streams(d)
    return d


def _streams(d: Path) -> None:
    """A small valid stream, one without its goal, one without frames, one whose times go
    back (cfplan run --stream)."""
    from cfplan.storage.camera import read_camera
    from cfplan.storage.stream import write_stream

    camera = read_camera(d / CAM)
    depth = np.full((camera.height, camera.width), 1.5, np.float32)
    q = np.array(yaml.safe_load((d / "task_0.yaml").read_text())["start_q"])
    frames = [(0.1 * k, depth, q) for k in range(2)]
    goal = yaml.safe_load((d / "task_0.yaml").read_text())["goal"]
    for name in ("stream_ok", "stream_no_goal", "stream_no_frames", "stream_back"):
        write_stream(d / name, camera, goal, frames)
    (d / "stream_no_goal" / "task.yaml").unlink()
    (d / "stream_no_frames" / "frames.csv").unlink()
    csv = d / "stream_back" / "frames.csv"
    csv.write_text(csv.read_text().replace("0.100000,", "0.000000,"))


def _edited_scenes(d: Path, name: str, dataset: str, change) -> None:
    """A copy of s.h5 whose scene 0 dataset (or, with dataset '/', root) is changed."""
    shutil.copy(d / "s.h5", d / name)
    with h5py.File(d / name, "a") as f:
        if dataset == "/":
            change(f.attrs)
            return
        g = f["scene_000000"]
        value = change(g[dataset][()])
        del g[dataset]
        g[dataset] = value


def _hostile_files(d: Path) -> None:
    """Files whose contents are wrong: NaN, wrong shapes, binary bytes, foreign pickles;
    and inputs placed where an output folder would write."""
    import torch
    from PIL import Image

    (d / "binary.yaml").write_bytes(bytes(range(256)) * 4)
    Image.new("RGB", (8, 8), (200, 30, 30)).save(d / "photo.png")  # the user's own picture
    nan_at = lambda a, i=0: np.where(np.arange(a.size).reshape(a.shape) == i, np.nan, a)  # noqa: E731
    _edited_scenes(d, "nan_voxels.h5", "voxels", nan_at)
    _edited_scenes(d, "nan_goal.h5", "goal", nan_at)
    _edited_scenes(d, "nan_start.h5", "start_q", nan_at)
    _edited_scenes(d, "voxels_v3.h5", "voxels", lambda a: a[:, :3])
    _edited_scenes(d, "points_x2.h5", "points", lambda a: a[:, :2])
    _edited_scenes(d, "neg_size.h5", "prim_size", lambda a: -a)
    _edited_scenes(d, "neg_radius.h5", "voxels", lambda a: a * [1, 1, 1, -1])
    _edited_scenes(d, "wide_start.h5", "start_q", lambda a: a + [0, 0, 0, 3.5, 0, 0, 0])

    def not_yaml(attrs):
        attrs["config"] = "robot: [unclosed"

    _edited_scenes(d, "bad_config.h5", "/", not_yaml)
    shutil.copy(d / "l.h5", d / "l35.h5")
    with h5py.File(d / "l35.h5", "a") as f:
        for name in [k for k in f if k.startswith("scene_")]:
            gains = f[name]["gains"][()]
            del f[name]["gains"]
            f[name]["gains"] = gains[:35]
    torch.save({"kind": "cfplan.model", "schema_version": 1}, d / "no_keys.pt")
    one = np.zeros((480, 640), np.float32)
    one[240, 320] = 1.0
    np.save(d / "one_pixel.npy", one)
    depth = np.asarray(cfplan_read_depth(d), np.float32)
    np.save(d / "complex.npy", depth.astype(np.complex64))
    np.save(d / "depth.npy", depth)
    for folder, name, source in (
        ("o_cam", "summary.json", CAM),
        ("o_depth", "trajectory.png", "depth_0.png"),
        ("o_gains", "trajectory.csv", G),
        ("o_scenes", "summary.json", S),
        ("r_scenes", "report.md", S),
        ("r_fixed", "success.png", G),
    ):
        (d / folder).mkdir()
        shutil.copy(d / source, d / folder / name)
    (d / "tf").mkdir()  # a scenes file under the name of tune-fixed's cache of tf/t.yaml
    shutil.copy(d / "s.h5", d / "tf" / "t.yaml.partial.npz")


def cfplan_read_depth(d: Path) -> np.ndarray:
    from cfplan.storage.camera import read_camera, read_depth

    return read_depth(d / "depth_0.png", read_camera(d / CAM))


def invoke(*args: str) -> tuple[int, str, str]:
    """cli.main with these arguments: (exit code, stdout, stderr)."""
    import contextlib
    import io

    out, err = io.StringIO(), io.StringIO()
    argv = sys.argv
    sys.argv = ["cfplan", *args]
    try:
        with contextlib.redirect_stdout(out), contextlib.redirect_stderr(err):
            cli.main()
        code = 0
    except SystemExit as exc:
        code = int(exc.code or 0)
    finally:
        sys.argv = argv
    return code, out.getvalue(), err.getvalue()


def hashes(folder: Path) -> dict[str, str]:
    return {
        str(p.relative_to(folder)): hashlib.sha256(p.read_bytes()).hexdigest()
        for p in sorted(folder.rglob("*"))
        if p.is_file()
    }


def camera_with(files: Path, **changes) -> Path:
    data = yaml.safe_load((files / "camera_0.yaml").read_text())
    T = np.array(data["base_T_camera"], float)
    if "rotation_scale" in changes:
        T[:3, :3] *= changes.pop("rotation_scale")
    if "reflect" in changes:
        changes.pop("reflect")
        T[:3, 0] *= -1
    if "zero_rotation" in changes:
        changes.pop("zero_rotation")
        T[:3, :3] = 0
    if "last_row" in changes:
        T[3] = changes.pop("last_row")
    if "nan" in changes:
        changes.pop("nan")
        T[0, 3] = np.nan
    data["base_T_camera"] = T.tolist()
    data.update(changes)
    path = files.parent / f"cam_{abs(hash(repr(sorted(data.items())))) % 10**8}.yaml"
    path.write_text(yaml.safe_dump(data))
    return path


def depth_task(files: Path, camera: Path | None = None, goal=None, start=None) -> list[str]:
    task = yaml.safe_load((files / "task_0.yaml").read_text())
    return [
        "plan", "--depth", str(files / "depth_0.png"), "--camera",
        str(camera or files / "camera_0.yaml"),
        "--goal", *map(str, task["goal"] if goal is None else goal),
        "--start-q", *map(str, task["start_q"] if start is None else start),
    ]  # fmt: skip


def out_dir(files: Path) -> str:
    return str(files.parent / "out")


S, L, M, G, CAM = "s.h5", "l.h5", "m.pt", "g.yaml", "camera_0.yaml"


@functools.cache  # built once per folder: it writes the camera files it names
def cases(f: Path) -> list[tuple[list[str], str]]:
    """(arguments, a phrase the one error line must hold)."""
    p = lambda name: str(f / name)  # noqa: E731
    train = ["train", "--scenes", p(S), "--labels", p(L), "--epochs", "1", "--batch", "2"]
    tune = ["tune-fixed", "--scenes", p(S), "--evals", "2", "--batch", "2", *FAST]
    label = ["label", "--scenes", p(S), "--evals", "2", "--batch", "2", *FAST]
    gen = ["gen-scenes", "--n", "1", "--config", str(SMOKE)]
    bank = ["label-bank", "--scenes", p(S), *FAST]
    evaluate = ["evaluate", "--config", str(SMOKE)]
    plan = ["plan", "--scenes", p(S), "--config", str(SMOKE)]
    big_q = yaml.safe_load((f / "task_0.yaml").read_text())["start_q"]
    big_q[0] = 5.0
    nan_q = ["nan"] * 7
    magic, six = "[had,goal,magic,had,had,had,had]", "[had,goal,had,had,had,had]"
    return [
        # outputs that are inputs or files of another kind
        ([*train, "--out", p(S), *FAST], "also the --scenes input"),
        ([*train, "--out", p(L), *FAST], "also the --labels input"),
        ([*train, "--out", p(CAM), *FAST], "a camera file"),
        ([*train, "--out", p("a_folder"), *FAST], "is a folder"),
        ([*train, "--out", p(M), *FAST, "--set", "train.lr=0.01"], "other 'train' settings"),
        ([*tune, "--out", p(CAM)], "a camera file"),
        ([*tune, "--out", p(S)], "also the --scenes input"),
        ([*tune, "--out", str(f / "missing" / "g.yaml")], "does not exist"),
        ([*label, "--out", p(S)], "also the --scenes input"),
        ([*label, "--out", p(CAM)], "a camera file"),
        ([*label, "--out", p(M)], "'cfplan.model' file"),
        ([*bank, "--model", p(M), "--out", p(S)], "also the --scenes input"),
        ([*bank, "--model", p(M), "--out", p(M)], "also the --model input"),
        ([*bank, "--model", p(M), "--out", p(L)], "'cfplan.labels' file"),
        ([*bank, "--model", p("typo.pt"), "--out", p("o.h5")], "not found"),
        ([*train, "--out", p("c.pt"), *FAST, "--set", "train.target=choice"], "label-bank"),
        ([*gen, "--out", p(L)], "'cfplan.labels' file"),
        ([*gen, "--out", p(CAM)], "a camera file"),
        ([*gen, "--out", p(M)], "'cfplan.model' file"),
        ([*gen, "--out", p(S), "--seed", "9"], "different 'root_seed'"),
        ([*evaluate, "--scenes", p("typo.h5"), "--out", p("report")], "not found"),
        ([*evaluate, "--scenes", p(L), "--out", p("report")], "expected a 'cfplan.scenes'"),
        ([*evaluate, "--scenes", p("empty.h5"), "--out", p("report")], "holds no scenes"),
        ([*evaluate, "--scenes", p(S), "--out", p(S)], "also the --scenes input"),
        ([*evaluate, "--scenes", p(S), "--out", p("report"), "--rrt-iterations", "0"],
         "rrt-iterations"),
        ([*evaluate, "--scenes", p(S), "--out", p("report"), "--methods", "magic"], "magic"),
        ([*evaluate, "--scenes", p(S), "--out", p("report"), "--methods", "learned"], "--model"),
        (["show-scene", p(S), "--out", p("x.xyz")], "name a .png file"),
        (["show-scene", p(S), "--out", p(CAM)], "name a .png file"),
        (["show-scene", p(S), "--out", p("depth_0.png")], "a 16-bit depth image"),
        (["show-scene", p(S), "--out", p("photo.png")], "cfplan did not draw"),
        ([*plan, "--out", p(S)], "also the --scenes input"),
        ([*plan, "--out", p(L)], "is a 'cfplan.labels' file"),
        ([*plan, "--out", out_dir(f), "--gains", p("other_labels.h5")], "not found"),
        ([*plan, "--out", out_dir(f), "--index", "7"], "no scene 7"),
        (["plan", "--scenes", p("broken.h5"), "--out", out_dir(f)], "lacks"),
        # unsafe inputs to plan --depth
        ([*depth_task(f, camera_with(f, rotation_scale=2.0)), "--out", out_dir(f)], "orthonormal"),
        ([*depth_task(f, camera_with(f, reflect=True)), "--out", out_dir(f)], "reflection"),
        ([*depth_task(f, camera_with(f, zero_rotation=True)), "--out", out_dir(f)], "orthonormal"),
        ([*depth_task(f, camera_with(f, last_row=[0, 0, 1, 1])), "--out", out_dir(f)], "last row"),
        ([*depth_task(f, camera_with(f, nan=True)), "--out", out_dir(f)], "finite"),
        ([*depth_task(f, camera_with(f, fx=-500.0)), "--out", out_dir(f)], "fx"),
        ([*depth_task(f, camera_with(f, fx=0)), "--out", out_dir(f)], "fx"),
        ([*depth_task(f, camera_with(f, width=-160)), "--out", out_dir(f)], "width"),
        ([*depth_task(f, camera_with(f, width=640.7)), "--out", out_dir(f)], "width"),
        ([*depth_task(f, camera_with(f, depth_scale=0)), "--out", out_dir(f)], "depth_scale"),
        ([*depth_task(f, start=big_q), "--out", out_dir(f)], "joint 1 = 5.0000 rad"),
        ([*depth_task(f, start=nan_q), "--out", out_dir(f)], "finite"),
        ([*depth_task(f, goal=["nan", "0", "0.5"]), "--out", out_dir(f)], "finite"),
        ([*depth_task(f, goal=[5, 0, 0.5]), "--out", out_dir(f)], "outside the perceived"),
        (
            # 3 cm voxel spheres: at 2 cm this pose clears the table by 3 mm
            [*depth_task(f, start=[0, 1.2, 0, -1.0, 0, 2.0, 0.785]), "--out", out_dir(f),
             "--set", "perception.voxel_radius=0.03"],
            "in collision",
        ),
        ([*depth_task(f), "--out", out_dir(f), "--model", p(M), "--gains", p(G)], "not both"),
        ([*depth_task(f), "--out", out_dir(f), "--gains", p(L)], "labels file"),
        (
            [*depth_task(f), "--out", out_dir(f), "--gains", "default", "--candidates", "8"],
            "needs a model",
        ),
        ([*depth_task(f), "--out", out_dir(f), "--pick", "best"], "--pick must be one of"),
        ([*depth_task(f), "--out", out_dir(f), "--set", "verify.give_way_time=-1"], "give_way"),
        ([*depth_task(f), "--out", out_dir(f), "--model", p(M), "--candidates", "0"], "between 1"),
        ([*depth_task(f), "--out", p(CAM)], "also the --camera input"),
        ([*depth_task(f), "--out", p("depth_0.png")], "also the --depth input"),
        ([*depth_task(f), "--out", p(G)], "a 'cfplan.gains' file"),
        # config and option values
        ([*gen, "--out", p("n.h5"), "--n", "99999999999999999999"], "--n must be between"),
        ([*gen, "--out", p("n.h5"), "--set", "camera.width=-160"], "camera.width"),
        ([*gen, "--out", p("n.h5"), "--set", "perception.n_points=0"], "perception.n_points"),
        ([*gen, "--out", p("n.h5"), "--set", "camera.fov_deg=200"], "camera.fov_deg"),
        ([*tune, "--out", p("t.yaml"), "--set", "label.space=wide"], "label.space"),
        ([*label, "--out", p("n.h5"), "--set", "label.optimizer=bogus"], "label.optimizer"),
        ([*label, "--out", p("n.h5"), "--workers", "0"], "--workers"),
        ([*label, "--out", p("n.h5"), "--backend", "dask", "--scheduler", "notaurl"], "tcp://"),
        (["label", "--scenes", p("empty.h5"), "--out", p("n.h5"), *FAST], "holds no scenes"),
        ([*label, "--out", p("n.h5"), "--set", "perception.voxel_radius=0.05"], "of radius"),
        ([*tune, "--out", p("t.yaml"), "--set", "perception.voxel_radius=0.05"], "of radius"),
        ([*plan, "--out", out_dir(f), "--set", f"planner.heuristics={magic}"], "'magic'"),
        ([*plan, "--out", out_dir(f), "--set", f"planner.heuristics={six}"], "7 heuristics"),
        ([*train[:-4], "--epochs", "0", "--out", p("n.pt"), *FAST], "train.epochs"),
        ([*train, "--out", p("n.pt"), *FAST, "--device", "tpu"], "--device"),
        ([*label, "--out", p("n.h5"), "--evals", "4", "--batch", "8"], "at least batch"),
        (["export-model", "--model", p(M), "--out", p(M)], "also the --model input"),
        (["export-model", "--model", p(G), "--out", p("n.npz")], "not a readable cfplan"),
        (["export-model", "--model", p("none.pt"), "--out", p("n.npz")], "not found"),
        (["export-model", "--model", p(M), "--out", p(S)], "'cfplan.scenes' file"),
        (["export-model", "--model", p(M), "--out", p("no/n.npz")], "does not exist"),
        # seeds, non-finite and unbounded values (issue 25)
        ([*gen, "--out", p("n.h5"), "--seed", "-1"], "--seed"),
        ([*gen, "--out", p("n.h5"), "--seed", "9223372036854775808"], "--seed"),
        ([*depth_task(f), "--out", out_dir(f), "--seed", "-5"], "--seed"),
        ([*label, "--out", p("n.h5"), "--set", "label.seed=-1"], "label.seed"),
        ([*label, "--out", p("n.h5"), "--set", "label.seed=99999999999999999999"], "label.seed"),
        ([*train, "--out", p("n.pt"), *FAST, "--set", "train.seed=-1"], "train.seed"),
        ([*train, "--out", p("n.pt"), *FAST, "--set", "train.lr=.inf"], "train.lr"),
        ([*gen, "--out", p("x" * 300 + ".h5")], "longer than 255"),
        ([*gen, "--out", p("n.h5"), "--set", "camera.far=.inf"], "camera.far"),
        ([*gen, "--out", p("n.h5"), "--set", "camera.eye=[.nan,0,1]"], "camera.eye"),
        ([*gen, "--out", p("n.h5"), "--set", "camera.up=[-1.5,0,-0.95]"], "camera.up"),
        ([*plan, "--out", out_dir(f), "--set", "planner.gains.k_p=.nan"], "planner.gains.k_p"),
        ([*plan, "--out", out_dir(f), "--set", "rollout.time_limit=.inf"], "rollout.time_limit"),
        ([*plan, "--out", out_dir(f), "--set", "rollout.control_dt=.inf"], "rollout.control_dt"),
        ([*plan, "--out", out_dir(f), "--set", "planner.dt=1e-9"], "planner.dt"),
        ([*plan, "--out", out_dir(f), "--set", "cost.success_distance=100"], "success_distance"),
        ([*depth_task(f), "--out", out_dir(f), "--set", "perception.voxel_pitch=.inf"], "pitch"),
        ([*depth_task(f), "--out", out_dir(f), "--set", "planner.max_speed=.inf"], "max_speed"),
        ([*depth_task(f), "--out", out_dir(f), "--pick", ""], "--pick must be one of"),
        # files of the wrong kind or contents
        ([*gen, "--out", p("n.h5"), "--config", p("binary.yaml")], "not text"),
        ([*depth_task(f, Path(p("binary.yaml"))), "--out", out_dir(f)], "not text"),
        ([*depth_task(f, camera_with(f, fx=1e-300)), "--out", out_dir(f)], "fx"),
        (["plan", "--scenes", p("nan_voxels.h5"), "--out", out_dir(f)], "'voxels' holds NaN"),
        (["plan", "--scenes", p("nan_goal.h5"), "--out", out_dir(f)], "'goal' holds NaN"),
        (["plan", "--scenes", p("nan_start.h5"), "--out", out_dir(f)], "'start_q' holds NaN"),
        (["plan", "--scenes", p("voxels_v3.h5"), "--out", out_dir(f)], "'voxels' has shape"),
        (["plan", "--scenes", p("points_x2.h5"), "--out", out_dir(f)], "'points' has shape"),
        (["plan", "--scenes", p("neg_size.h5"), "--out", out_dir(f)], "size is not positive"),
        (["plan", "--scenes", p("neg_radius.h5"), "--out", out_dir(f)], "voxel radius"),
        (["plan", "--scenes", p("wide_start.h5"), "--out", out_dir(f)], "joint limits"),
        (["plan", "--scenes", p("bad_config.h5"), "--out", out_dir(f)], "not valid YAML"),
        ([*train[:4], p("l35.h5"), *train[5:], "--out", p("n.pt"), *FAST], "36 gains"),
        ([*depth_task(f), "--out", out_dir(f), "--model", p("no_keys.pt")], "not a usable"),
        ([*depth_task(f), "--out", out_dir(f), "--model", p(G)], "not a readable cfplan"),
        ([*depth_task(f, goal=[0, 0, 0.15]), "--out", out_dir(f)], "robot's own base"),
        ([*depth_task(f), "--out", out_dir(f), "--set", "perception.min_valid_share=0.9"],
         "min_valid_share"),
        (["plan", "--depth", p("complex.npy"), *depth_task(f)[3:], "--out", out_dir(f)],
         "real numbers"),
        (["plan", "--depth", p("one_pixel.npy"), *depth_task(f)[3:], "--out", out_dir(f)],
         "min_valid_share"),
        # inputs where an output would go
        ([*depth_task(f, Path(p("o_cam/summary.json"))), "--out", p("o_cam")], "would write"),
        (["plan", "--depth", p("o_depth/trajectory.png"), *depth_task(f)[3:], "--out",
          p("o_depth")], "would write"),
        ([*depth_task(f), "--gains", p("o_gains/trajectory.csv"), "--out", p("o_gains")],
         "would write"),
        (["plan", "--scenes", p("o_scenes/summary.json"), "--out", p("o_scenes")], "would write"),
        ([*evaluate, "--scenes", p("r_scenes/report.md"), "--out", p("r_scenes")], "would write"),
        ([*evaluate, "--scenes", p(S), "--fixed", p("r_fixed/success.png"), "--out",
          p("r_fixed")], "would write"),
        (["tune-fixed", "--scenes", p("tf/t.yaml.partial.npz"), "--out", p("tf/t.yaml"), *FAST],
         "would write"),
        # recorded streams
        (["run", "--stream", p("no_stream"), "--out", out_dir(f)], "is not a folder"),
        (["run", "--stream", p("stream_no_frames"), "--out", out_dir(f)], "no frames.csv"),
        (["run", "--stream", p("stream_back"), "--out", out_dir(f)], "must increase"),
        (["run", "--stream", p("stream_no_goal"), "--out", out_dir(f)], "give --goal"),
        (["run", "--stream", p("stream_ok"), "--out", p("stream_ok/frames.csv")], "not a folder"),
        (["run", "--stream", p("stream_ok"), "--goal", "nan", "0", "0", "--out", out_dir(f)],
         "finite"),
    ]  # fmt: skip


N_CASES = 132  # the length of cases(): one test each


def test_every_case_has_its_test(files):
    assert len(cases(files)) == N_CASES >= 40


@pytest.mark.parametrize("k", range(N_CASES))
def test_bad_input_is_one_line_exit_2_and_changes_nothing(files, k):
    args, phrase = cases(files)[k]
    before = hashes(files)
    code, _, err = invoke(*args)
    lines = [line for line in err.splitlines() if line.strip()]
    assert code == 2, (args, err)
    assert len(lines) == 1 and lines[0].startswith("error:"), err
    assert phrase in lines[0], lines[0]
    assert hashes(files) == before
    leftovers = [p.name for p in files.iterdir() if p.name.startswith(".") or ".partial" in p.name]
    assert not leftovers, leftovers


def test_no_command_prints_the_overview():
    code, out, err = invoke()
    assert code == 0 and "gen-scenes" in out and not err
