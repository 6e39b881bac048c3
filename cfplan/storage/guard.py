"""What an output path may be: never one of the command's inputs, never an existing file of
another kind. Every command asks here before it does any work."""

from __future__ import annotations

import os
import zipfile
from collections.abc import Sequence
from pathlib import Path

import yaml

from cfplan.errors import CfplanError

FOLDER = "folder"
GAINS_YAML = "cfplan.gains"
MODEL = "cfplan.model"
PORTABLE_MODEL = "cfplan.model.portable"
PNG = "a cfplan picture"
NAME_MAX = 255  # bytes in one file name on Linux, macOS and Windows file systems


def file_kind(path: Path) -> str:
    """What an existing path holds: 'folder', a cfplan HDF5 kind ('cfplan.scenes', ...),
    'cfplan.model' (a torch checkpoint), 'cfplan.model.portable' (its export),
    'cfplan.gains' (a gains YAML), or a description of anything else."""
    if path.is_dir():
        return FOLDER
    with open(path, "rb") as f:
        head = f.read(26)
    if head[:8] == b"\x89PNG\r\n\x1a\n":
        bit_depth, colour_type = head[24], head[25]
        if bit_depth == 16 and colour_type == 0:
            return "a 16-bit depth image"
        return PNG if _made_by_cfplan(path) else "a PNG picture that cfplan did not draw"
    try:
        if _has_hdf5_signature(path):
            import h5py  # here: plan --depth loads this module and reads no HDF5

            with h5py.File(path, "r") as f:
                kind = f.attrs.get("kind")
            return str(kind) if kind else "an HDF5 file of another program"
    except OSError:
        return "an unreadable file"
    if zipfile.is_zipfile(path):
        with zipfile.ZipFile(path) as z:
            names = z.namelist()
            if any(name.endswith("data.pkl") for name in names):
                return MODEL
            if "meta.npy" in names:  # learn.portable's export
                return PORTABLE_MODEL
        return "a zip file"
    try:
        data = yaml.safe_load(path.read_text())
    except (UnicodeDecodeError, yaml.YAMLError, OSError):
        return "a file of another kind"
    if isinstance(data, dict) and ("gains" in data or {"k_p", "r_d"} <= set(data)):
        return GAINS_YAML
    if isinstance(data, dict) and "base_T_camera" in data:
        return "a camera file"
    return "a file of another kind"


HDF5_SIGNATURE = b"\x89HDF\r\n\x1a\n"


def _has_hdf5_signature(path: Path) -> bool:
    """HDF5's superblock signature at offset 0, 512, 1024, 2048, ... (where the format
    allows it, after a user block): what h5py.is_hdf5 tests, without importing h5py."""
    size = path.stat().st_size
    offset = 0
    with open(path, "rb") as f:
        while offset + len(HDF5_SIGNATURE) <= size:
            f.seek(offset)
            if f.read(len(HDF5_SIGNATURE)) == HDF5_SIGNATURE:
                return True
            offset = 512 if offset == 0 else 2 * offset
    return False


def _made_by_cfplan(png: Path) -> bool:
    """True for a PNG whose Software tag cfplan wrote (viz.plots): pictures cfplan may
    replace, unlike a photo of the user's under the same name."""
    from PIL import Image, UnidentifiedImageError

    try:
        with Image.open(png) as im:
            return str(im.info.get("Software", "")).startswith("cfplan")
    except (UnidentifiedImageError, OSError, SyntaxError, ValueError):
        return False


def _check_name(out: Path) -> None:
    """One line instead of the system's error for a name it cannot hold."""
    longest = max((len(part.encode()) for part in out.parts), default=0)
    if longest > NAME_MAX:
        raise CfplanError(f"--out: a name in {str(out)[:60]}... is longer than {NAME_MAX} bytes")


def same_file(a: Path, b: Path) -> bool:
    if a.exists() and b.exists():
        return os.path.samefile(a, b)
    return a.resolve() == b.resolve()


def check_output(
    out: Path, kind: str, inputs: dict[str, Path | None], writes: Sequence[str] = ()
) -> Path:
    """`out` as a Path, if it is no input and either absent or already of `kind`; else
    CfplanError saying which input or what the existing file is. writes: the other files
    the command writes, names inside a folder `out` or beside a file `out` (its cache, its
    last checkpoint); none of them may be an input either. For files, the folder must exist
    and be writable."""
    out = Path(out)
    _check_name(out)
    for flag, path in inputs.items():
        if path is not None and same_file(out, Path(path)):
            raise CfplanError(f"--out {out} is also the {flag} input; choose another output")
    place = out if kind == FOLDER else out.parent
    for name in writes:
        for flag, path in inputs.items():
            if path is not None and same_file(place / name, Path(path)):
                raise CfplanError(
                    f"the {flag} input {path} is a file that --out {out} would write "
                    f"({name}); move it or choose another output"
                )
    if out.exists():
        found = file_kind(out)
        if found != kind:
            wanted = "a folder" if kind == FOLDER else f"a '{kind}' file"
            what = (
                "a folder"
                if found == FOLDER
                else (f"a '{found}' file" if found.startswith("cfplan.") else found)
            )
            raise CfplanError(
                f"--out {out} exists and is {what}, not {wanted}; it is left untouched: "
                "choose another output"
            )
    if kind != FOLDER:
        parent = out.parent
        if not parent.is_dir():
            raise CfplanError(f"cannot write {out}: folder {parent} does not exist")
        if not os.access(parent, os.W_OK):
            raise CfplanError(f"cannot write {out}: folder {parent} is not writable")
    return out
