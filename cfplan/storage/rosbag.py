"""A recorded stream as a ROS 2 bag (a rosbag2 folder: metadata.yaml and its .db3 or .mcap
file), read through the `rosbags` package (the `[ros]` extra) for `cfplan run --stream`:

- depth: the one sensor_msgs/msg/Image topic in 16UC1 (millimetres) or 32FC1 (metres);
  each message one frame, timed by its header stamp;
- intrinsics: the sensor_msgs/msg/CameraInfo topic of the image's frame (its K, width,
  height; the first message);
- joint states: sensor_msgs/msg/JointState with panda_joint1..7 (or fr3_joint1..7),
  interpolated to each frame's time (held beyond the first and the last state);
- extrinsics: the static transforms (/tf_static) from the robot's base frame (panda_link0,
  fr3_link0, base_link or base) to the image's frame; without them, base_T_camera of a
  camera.yaml beside metadata.yaml.

A fixed camera only (a camera on the hand would need the arm's transforms per frame).
write_bag writes a stream (storage.stream) as such a bag (scripts/tools/stream_to_bag.py).
"""

from __future__ import annotations

from collections.abc import Iterator
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from cfplan.errors import CfplanError
from cfplan.storage.camera import CameraFile, read_camera

IMAGE = "sensor_msgs/msg/Image"
CAMERA_INFO = "sensor_msgs/msg/CameraInfo"
JOINT_STATE = "sensor_msgs/msg/JointState"
TF = "tf2_msgs/msg/TFMessage"
# encoding: (pixel type, metres per unit)
DEPTH_ENCODINGS = {
    "16UC1": (np.uint16, 0.001),
    "mono16": (np.uint16, 0.001),
    "32FC1": (np.float32, 1.0),
}
BASE_FRAMES = ("panda_link0", "fr3_link0", "base_link", "base")
ARM_PREFIXES = ("panda_", "fr3_")
MILLIMETRE = 0.001


def is_bag(folder: Path) -> bool:
    return (Path(folder) / "metadata.yaml").is_file()


def _rosbags():
    try:
        from rosbags.highlevel import AnyReader
        from rosbags.typesys import Stores, get_typestore
    except ImportError:
        raise CfplanError(
            "reading a ROS 2 bag needs the rosbags package: pip install 'cfplan[ros]'"
        ) from None
    return AnyReader, get_typestore(Stores.ROS2_HUMBLE)


@dataclass(frozen=True)
class BagStream:
    """A bag read as storage.stream.Stream is: camera, goal (None: a bag holds no task),
    t (F,) s from the first frame's stamp, q (F, 7), frames() one by one."""

    folder: Path
    camera: CameraFile
    goal: None
    t: np.ndarray
    q: np.ndarray
    depth_topic: str
    stamps: np.ndarray  # (F,) int ns, the frames' header stamps

    def frames(self) -> Iterator[tuple[float, np.ndarray, np.ndarray]]:
        """(t, depth (H, W) m, q (7,)), each image decoded when it is reached."""
        AnyReader, typestore = _rosbags()
        with AnyReader([self.folder], default_typestore=typestore) as reader:
            wanted = [c for c in reader.connections if c.topic == self.depth_topic]
            k = 0
            for conn, _, raw in reader.messages(connections=wanted):
                msg = reader.deserialize(raw, conn.msgtype)
                if k < len(self.t) and _stamp(msg.header) == self.stamps[k]:
                    yield float(self.t[k]), decode_depth(msg, self.camera), self.q[k]
                    k += 1


def read_bag(folder: str | Path) -> BagStream:
    """The stream in a rosbag2 folder; CfplanError naming what is missing or malformed."""
    folder = Path(folder)
    AnyReader, typestore = _rosbags()
    try:
        with AnyReader([folder], default_typestore=typestore) as reader:
            return _read(folder, reader)
    except CfplanError:
        raise
    except Exception as exc:  # rosbags' own errors: a damaged or foreign bag
        raise CfplanError(f"--stream {folder}: cannot read the ROS 2 bag ({exc})") from None


def _read(folder: Path, reader) -> BagStream:
    by_type: dict[str, list] = {}
    for conn in reader.connections:
        by_type.setdefault(conn.msgtype, []).append(conn)
    depth_conn, _, frame = _depth_topic(reader, by_type.get(IMAGE, []), folder)
    stamps = []
    for conn, _, raw in reader.messages(connections=[depth_conn]):
        stamps.append(_stamp(reader.deserialize(raw, conn.msgtype).header))
    stamps = np.array(stamps, np.int64)
    if np.any(np.diff(stamps) <= 0):
        raise CfplanError(f"--stream {folder}: the depth images' stamps must increase")
    K, width, height = _intrinsics(reader, by_type.get(CAMERA_INFO, []), frame, folder)
    base_T_camera = _extrinsics(reader, by_type.get(TF, []), frame, folder)
    # frames() decodes each image to metres; depth_scale is what a 16-bit PNG of it uses
    camera = CameraFile(width, height, K, MILLIMETRE, base_T_camera)
    q = _joints_at(reader, by_type.get(JOINT_STATE, []), stamps, folder)
    t = (stamps - stamps[0]) * 1e-9
    return BagStream(folder, camera, None, t, q, depth_conn.topic, stamps)


def _stamp(header) -> int:
    return int(header.stamp.sec) * 1_000_000_000 + int(header.stamp.nanosec)


def _depth_topic(reader, images, folder: Path):
    """The one Image topic whose first message has a depth encoding: (connection,
    encoding, the image's frame_id)."""
    found = []
    for conn in images:
        for c, _, raw in reader.messages(connections=[conn]):
            msg = reader.deserialize(raw, c.msgtype)
            if msg.encoding in DEPTH_ENCODINGS:
                found.append((conn, msg.encoding, msg.header.frame_id))
            break
    if len(found) != 1:
        topics = ", ".join(c.topic for c in images) or "none"
        raise CfplanError(
            f"--stream {folder}: needs exactly one depth image topic (sensor_msgs/Image in "
            f"{', '.join(DEPTH_ENCODINGS)}); image topics: {topics}"
        )
    return found[0]


def _intrinsics(reader, infos, frame: str, folder: Path):
    for conn in infos:
        for c, _, raw in reader.messages(connections=[conn]):
            msg = reader.deserialize(raw, c.msgtype)
            if msg.header.frame_id == frame or len(infos) == 1:
                # a copy: the message's view of the bag is read-only, and a read-only K
                # would make numba compile each perception kernel once more (2-3 s)
                K = np.array(msg.k, float).reshape(3, 3)
                return K, int(msg.width), int(msg.height)
            break
    raise CfplanError(f"--stream {folder}: no sensor_msgs/CameraInfo for frame '{frame}'")


def _extrinsics(reader, tf_conns, frame: str, folder: Path) -> np.ndarray:
    """base_T_camera (4, 4): the static transforms chained from a base frame to `frame`,
    else camera.yaml's beside the bag."""
    parent_of: dict[str, tuple[str, np.ndarray]] = {}
    for conn in tf_conns:
        if conn.topic != "/tf_static":
            continue
        for c, _, raw in reader.messages(connections=[conn]):
            for tr in reader.deserialize(raw, c.msgtype).transforms:
                parent_of[tr.child_frame_id] = (tr.header.frame_id, _matrix(tr.transform))
    T, at = np.eye(4), frame
    while at in parent_of and at not in BASE_FRAMES:
        parent, link = parent_of[at]
        T, at = link @ T, parent
    if at in BASE_FRAMES:
        return T
    if (folder / "camera.yaml").is_file():
        return read_camera(folder / "camera.yaml").base_T_camera
    raise CfplanError(
        f"--stream {folder}: no static transform from {' / '.join(BASE_FRAMES)} to the depth "
        f"image's frame '{frame}' (/tf_static), and no camera.yaml beside metadata.yaml"
    )


def _matrix(transform) -> np.ndarray:
    from cfplan.core.geometry import quat_to_matrix

    r = transform.rotation
    T = np.eye(4)
    T[:3, :3] = quat_to_matrix(np.array([r.x, r.y, r.z, r.w]))
    tr = transform.translation
    T[:3, 3] = (tr.x, tr.y, tr.z)
    return T


def _joints_at(reader, conns, stamps: np.ndarray, folder: Path) -> np.ndarray:
    """(F, 7) the arm's joint angles at each stamp, linearly interpolated."""
    times, rows = [], []
    for conn in conns:
        for c, _, raw in reader.messages(connections=[conn]):
            msg = reader.deserialize(raw, c.msgtype)
            q = _arm_joints(list(msg.name), np.asarray(msg.position, float))
            if q is not None:
                times.append(_stamp(msg.header))
                rows.append(q)
    if not rows:
        raise CfplanError(
            f"--stream {folder}: no sensor_msgs/JointState with panda_joint1..7 (or fr3_)"
        )
    order = np.argsort(times, kind="stable")
    times, rows = np.asarray(times, np.int64)[order], np.asarray(rows)[order]
    # relative to the first frame: nanoseconds since 1970 overflow float64's exact range
    at, known = (stamps - stamps[0]).astype(float), (times - stamps[0]).astype(float)
    return np.column_stack([np.interp(at, known, rows[:, j]) for j in range(7)])


def _arm_joints(names: list[str], positions: np.ndarray) -> np.ndarray | None:
    for prefix in ARM_PREFIXES:
        wanted = [f"{prefix}joint{i}" for i in range(1, 8)]
        if set(wanted) <= set(names):
            return np.array([positions[names.index(n)] for n in wanted])
    return None


def decode_depth(msg, camera: CameraFile) -> np.ndarray:
    """(H, W) metres from a depth Image (0 where there is no return)."""
    dtype, scale = DEPTH_ENCODINGS[msg.encoding]
    data = np.asarray(msg.data, np.uint8)
    itemsize = np.dtype(dtype).itemsize
    if msg.height != camera.height or msg.width != camera.width:
        raise CfplanError(
            f"depth image {msg.width}x{msg.height} does not match the camera's "
            f"{camera.width}x{camera.height}"
        )
    rows = data[: msg.height * msg.step].reshape(msg.height, msg.step)[:, : msg.width * itemsize]
    order = ">" if msg.is_bigendian else "<"
    values = np.ascontiguousarray(rows).view(np.dtype(dtype).newbyteorder(order))
    depth = values.astype(np.float32) * np.float32(scale)
    depth[~np.isfinite(depth)] = 0.0
    return depth


CAMERA_FRAME = "camera_depth_optical_frame"
TOPICS = {
    "depth": "/camera/depth/image_rect_raw",
    "info": "/camera/depth/camera_info",
    "joints": "/joint_states",
    "tf": "/tf_static",
}


def write_bag(
    out: Path,
    camera: CameraFile,
    frames,
    joints=None,
    tf: bool = True,
    t0_ns: int = 1_700_000_000_000_000_000,
) -> None:
    """Write frames, a sequence of (t s, depth (H, W) m, q (7,)), as a rosbag2 folder `out`
    (which must not exist): depth as 16UC1 millimetres, CameraInfo, JointState
    (panda_joint1..7) at each frame's time (or at the times of joints, a sequence of (t,
    q (7,)), instead), the camera pose in /tf_static from panda_link0 (tf=False: none)."""
    from rosbags.rosbag2 import Writer

    _, typestore = _rosbags()
    T = typestore.types
    with Writer(out, version=8) as writer:
        conns = {
            "depth": writer.add_connection(TOPICS["depth"], IMAGE, typestore=typestore),
            "info": writer.add_connection(TOPICS["info"], CAMERA_INFO, typestore=typestore),
            "joints": writer.add_connection(TOPICS["joints"], JOINT_STATE, typestore=typestore),
            "tf": writer.add_connection(TOPICS["tf"], TF, typestore=typestore),
        }

        def put(kind: str, stamp: int, msg) -> None:
            writer.write(conns[kind], stamp, typestore.serialize_cdr(msg, msg.__msgtype__))

        def header(stamp: int, frame: str):
            sec, nanosec = divmod(stamp, 1_000_000_000)
            return T["std_msgs/msg/Header"](T["builtin_interfaces/msg/Time"](sec, nanosec), frame)

        def put_joints(stamp: int, q) -> None:
            names = [f"panda_joint{i}" for i in range(1, 8)]
            msg = T[JOINT_STATE](header(stamp, ""), names, np.asarray(q, float),
                                 np.zeros(0), np.zeros(0))  # fmt: skip
            put("joints", stamp, msg)

        if tf:
            put("tf", t0_ns, _tf_message(T, header(t0_ns, "panda_link0"), camera.base_T_camera))
        for t, q in joints or ():
            put_joints(t0_ns + int(round(t * 1e9)), q)
        for k, (t, depth, q) in enumerate(frames):
            stamp = t0_ns + int(round(t * 1e9))
            if k == 0:
                put("info", stamp, _camera_info(T, header(stamp, CAMERA_FRAME), camera))
            if joints is None:
                put_joints(stamp, q)
            mm = np.round(np.asarray(depth, float) / MILLIMETRE).clip(0, 65535).astype("<u2")
            h, w = mm.shape
            image = T[IMAGE](header(stamp, CAMERA_FRAME), h, w, "16UC1", 0, 2 * w,
                             mm.view(np.uint8).ravel())  # fmt: skip
            put("depth", stamp, image)


def _tf_message(T, header, base_T_camera: np.ndarray):
    from cfplan.core.geometry import matrix_to_quat

    x, y, z, w = matrix_to_quat(base_T_camera[:3, :3])
    p = base_T_camera[:3, 3]
    transform = T["geometry_msgs/msg/Transform"](
        T["geometry_msgs/msg/Vector3"](*map(float, p)),
        T["geometry_msgs/msg/Quaternion"](float(x), float(y), float(z), float(w)),
    )
    stamped = T["geometry_msgs/msg/TransformStamped"](header, CAMERA_FRAME, transform)
    return T[TF]([stamped])


def _camera_info(T, header, camera: CameraFile):
    K = np.asarray(camera.K, float)
    P = np.zeros((3, 4))
    P[:, :3] = K
    roi = T["sensor_msgs/msg/RegionOfInterest"](0, 0, 0, 0, False)
    return T[CAMERA_INFO](
        header, camera.height, camera.width, "plumb_bob", np.zeros(5), K.ravel(),
        np.eye(3).ravel(), P.ravel(), 0, 0, roi,
    )  # fmt: skip
