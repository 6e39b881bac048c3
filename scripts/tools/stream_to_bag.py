"""Write a recorded stream folder (camera.yaml, frames.csv, depth PNGs) as a ROS 2 bag:
depth as 16UC1 on /camera/depth/image_rect_raw, its CameraInfo, /joint_states
(panda_joint1..7) and the camera pose in /tf_static from panda_link0; what a robot's
recording looks like to `cfplan run --stream BAG --goal X Y Z`.

    python scripts/tools/stream_to_bag.py --stream examples/stream --out BAG
"""

from __future__ import annotations

import argparse
from pathlib import Path

from cfplan.storage.rosbag import write_bag
from cfplan.storage.stream import read_stream


def main() -> None:
    parser = argparse.ArgumentParser()
    parser.add_argument("--stream", required=True, type=Path)
    parser.add_argument("--out", required=True, type=Path, help="the bag folder (must not exist)")
    args = parser.parse_args()
    stream = read_stream(args.stream)
    write_bag(args.out, stream.camera, list(stream.frames()))
    print(f"wrote {args.out} ({len(stream.t)} frames)")


if __name__ == "__main__":
    main()
