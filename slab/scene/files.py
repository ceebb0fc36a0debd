"""Scene files: reading TOML (bounded), writing it back, the bundled scenes."""

from __future__ import annotations

import json
import os
from pathlib import Path

from .build import Scene, from_dict
from .schema import MAX_SCENE_BYTES, SceneError

try:  # Python >= 3.11
    import tomllib
except ModuleNotFoundError:  # pragma: no cover - Python 3.10
    import tomli as tomllib  # type: ignore[no-redef]


def load(path) -> Scene:
    """Read and validate a scene file (at most :data:`~slab.scene.schema.MAX_SCENE_BYTES`
    bytes are read: a larger file, or a device such as ``/dev/zero``, is refused)."""
    if not isinstance(path, (str, os.PathLike)):
        raise SceneError(None, "", f"a scene path is a str or Path, got {type(path).__name__}")
    path = Path(path)
    try:
        with open(path, "rb") as fh:
            raw = fh.read(MAX_SCENE_BYTES + 1)
    except FileNotFoundError:
        raise SceneError(path, "", "no such scene file") from None
    except OSError as exc:
        raise SceneError(path, "", f"cannot be read ({exc.strerror or exc})") from None
    if len(raw) > MAX_SCENE_BYTES:
        raise SceneError(path, "", f"is larger than {MAX_SCENE_BYTES // 1024} KiB; a scene is a short TOML text",
                         f"a TOML file of at most {MAX_SCENE_BYTES} bytes")
    try:
        text = raw.decode("utf-8")
    except UnicodeDecodeError:
        raise SceneError(path, "", "is not UTF-8 text (a scene is a TOML file)") from None
    return loads(text, source=str(path), default_name=path.stem)


def loads(text: str, source: str = "<scene>", default_name: str = "scene") -> Scene:
    """Validate a scene given as TOML text."""
    if not isinstance(text, str):
        raise SceneError(source, "", f"a scene is TOML text (a str), got {type(text).__name__}")
    if len(text) > MAX_SCENE_BYTES:
        raise SceneError(source, "", f"is longer than {MAX_SCENE_BYTES} characters; a scene is a short TOML text")
    try:
        data = tomllib.loads(text)
    except tomllib.TOMLDecodeError as exc:
        raise SceneError(source, "", f"not valid TOML: {exc}") from None
    data.setdefault("scene", {})
    if isinstance(data["scene"], dict):
        data["scene"].setdefault("name", default_name)
    return from_dict(data, source=source)


def bundled_scenes_dir() -> Path:
    """The bundled scenes: ``slab/scenes`` (package data; the project's top-level
    ``scenes/`` links to it)."""
    return Path(__file__).resolve().parent.parent / "scenes"


def default_scene_path() -> Path:
    return bundled_scenes_dir() / "isotropic_rigid.toml"


def dumps(scene_or_data) -> str:
    """TOML text of a scene's normalised content (a tiny writer: tables of scalars and
    lists, which is all a scene holds)."""
    data = scene_or_data.data if isinstance(scene_or_data, Scene) else scene_or_data
    lines: list[str] = []

    def emit(prefix, table):
        scalars = {k: v for k, v in table.items() if not isinstance(v, dict)}
        subs = {k: v for k, v in table.items() if isinstance(v, dict)}
        if prefix and (scalars or not subs):
            lines.append(f"[{prefix}]")
        for k, v in scalars.items():
            lines.append(f"{_toml_key(k)} = {_toml_value(v)}")
        if scalars:
            lines.append("")
        for k, v in subs.items():
            emit(f"{prefix}.{_toml_key(k)}" if prefix else _toml_key(k), v)

    emit("", data)
    return "\n".join(lines)


def _toml_key(k: str) -> str:
    return k if k.replace("_", "").replace("-", "").isalnum() else json.dumps(k)


def _toml_value(v) -> str:
    if isinstance(v, bool):
        return "true" if v else "false"
    if isinstance(v, (int, float)):
        return repr(v)
    if isinstance(v, str):
        return json.dumps(v)
    if isinstance(v, (list, tuple)):
        return "[" + ", ".join(_toml_value(x) for x in v) + "]"
    raise TypeError(type(v))
