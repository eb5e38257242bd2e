"""Only model files whose SHA-256 is trusted are ever loaded.

A TorchScript file is code: `torch.jit.load` runs what is in it. Before a node loads a map
it hashes the file and looks the digest up in

- the bundled manifest, models/MANIFEST.json: {"format": 1, "files": {"scn.pt":
  {"sha256": "<hex of the file bytes>", ...}, ...}}, and
- an optional user allow list: a file in the same JSON format, or `sha256sum` output
  ("<hex>  <name>" per line; # comments and blank lines ignored).

A match on the digest is enough (the name does not matter: a copy of scn.pt elsewhere is
as good as scn.pt). Anything else is refused with a ModelCheckError (a ValueError, so the
node exits with "cannot start").

Verify what you load: every trusted file (the model, the manifest, the allow list) is read
ONCE, and what is checked, parsed and loaded are those same bytes. Checking a path and then
opening it again lets the file (or a symlink) be swapped in between, so an untrusted map
would be loaded while the log says it was trusted. maps.model_file.load_trusted_map is the
one entry point that checks and loads; `read_file_once` gives the bytes and the real path of
the file they came from (symlinks resolved), which is what the logs name.
"""

from __future__ import annotations

import hashlib
import json
import os
import re
import stat
from dataclasses import dataclass
from pathlib import Path

from actionmap_teleop.resources import package_file

MANIFEST_NAME = "MANIFEST.json"
MANIFEST_FORMAT = 1
_HEX = re.compile(r"^[0-9a-f]{64}$")


class ModelCheckError(ValueError):
    pass


@dataclass(frozen=True)
class FileBytes:
    """The bytes of a file as read by one open(), and the real path of what was opened."""

    data: bytes
    path: Path  # as given
    real_path: Path  # symlinks resolved: the file the bytes came from

    @property
    def sha256(self) -> str:
        return hashlib.sha256(self.data).hexdigest()


def read_file_once(path: Path | str, what: str = "file") -> FileBytes:
    """Open `path` once and read all of it; FileNotFoundError when it is not a regular file.

    The real path is that of the open descriptor (/proc/self/fd on Linux), so it names the
    file actually read even if the path or a symlink on it changes during the call.
    """
    path = Path(path)
    try:
        # O_NONBLOCK: a FIFO at the path must not hang the open (it is refused below).
        f = open(path, "rb", opener=lambda p, flags: os.open(p, flags | os.O_NONBLOCK))  # noqa: SIM115
    except (FileNotFoundError, NotADirectoryError, IsADirectoryError) as err:
        raise FileNotFoundError(f"{what} {path} does not exist") from err
    with f:
        if not stat.S_ISREG(os.fstat(f.fileno()).st_mode):
            raise FileNotFoundError(f"{what} {path} is not a regular file")
        real = _descriptor_path(f.fileno(), path)
        data = f.read()
    return FileBytes(data, path, real)


def _descriptor_path(fd: int, path: Path) -> Path:
    try:
        real = os.readlink(f"/proc/self/fd/{fd}")
    except OSError:  # no procfs: resolve the name (racy, but only the log line depends on it)
        return path.resolve()
    return Path(real)


def sha256_file(path: Path | str) -> str:
    digest = hashlib.sha256()
    with Path(path).open("rb") as f:
        for block in iter(lambda: f.read(1 << 20), b""):
            digest.update(block)
    return digest.hexdigest()


def bundled_manifest() -> Path | None:
    try:
        return package_file("models", MANIFEST_NAME)
    except FileNotFoundError:
        return None


def read_digests(path: Path | str) -> dict[str, str]:
    """{digest: name} of a manifest (JSON, format 1) or a sha256sum-style allow list."""
    return parse_digests(read_file_once(path, "model allow list"))


def parse_digests(source: FileBytes) -> dict[str, str]:
    """{digest: name} from the bytes of a manifest or allow list (read once: read_file_once)."""
    path = source.real_path
    try:
        text = source.data.decode()
    except UnicodeDecodeError as err:
        raise ModelCheckError(f"{path} is not UTF-8 text: {err}") from err
    if text.lstrip().startswith("{"):
        return _read_manifest(path, text)
    digests = {}
    for n, line in enumerate(text.splitlines(), 1):
        line = line.strip()
        if not line or line.startswith("#"):
            continue
        digest, _, name = line.partition(" ")
        digest = digest.lower()
        if not _HEX.match(digest):
            raise ModelCheckError(f"{path}:{n}: not '<sha256 hex>  <name>': {line!r}")
        digests[digest] = name.strip().lstrip("*") or "?"
    return digests
def _read_manifest(path: Path, text: str) -> dict[str, str]:
    try:
        doc = json.loads(text)
    except json.JSONDecodeError as err:
        raise ModelCheckError(f"{path} is not valid JSON: {err}") from err
    files = doc.get("files") if isinstance(doc, dict) else None
    if not isinstance(doc, dict) or doc.get("format") != MANIFEST_FORMAT or not isinstance(files, dict):
        raise ModelCheckError(f'{path} is not a manifest {{"format": {MANIFEST_FORMAT}, "files": {{...}}}}')
    digests = {}
    for name, entry in files.items():
        digest = str(entry.get("sha256", "") if isinstance(entry, dict) else "").lower()
        if not _HEX.match(digest):
            raise ModelCheckError(f"{path}: entry {name!r} has no valid sha256")
        digests[digest] = name
    return digests


def _trust_sources(manifest: Path | str | None, allow_list: Path | str | None, what: Path) -> list[Path]:
    sources = []
    manifest = Path(manifest) if manifest else bundled_manifest()
    if manifest is not None:
        sources.append(manifest)
    if allow_list:
        sources.append(Path(allow_list))
    if not sources:
        raise ModelCheckError(
            f"cannot verify {what}: no models/{MANIFEST_NAME} is installed and no allow list was given"
        )
    return sources


def check_model_bytes(
    model: FileBytes, manifest: Path | str | None = None, allow_list: Path | str | None = None
) -> tuple[str, str]:
    """(digest, where it was trusted) of bytes read once; raises ModelCheckError otherwise.

    `manifest` None means the bundled models/MANIFEST.json; `allow_list` None means none.
    Each list is read once and parsed from those bytes; its real path is what is reported.
    """
    sources = _trust_sources(manifest, allow_list, model.path)
    trusted = []
    for source in sources:  # a broken list is an error, always
        raw = read_file_once(source, "model allow list")
        trusted.append((raw.real_path, parse_digests(raw)))
    digest = model.sha256
    for source, digests in trusted:
        if digest in digests:
            return digest, f"{source} ({digests[digest]})"
    shown = str(model.path) + (f" (-> {model.real_path})" if model.real_path != model.path else "")
    raise ModelCheckError(
        f"model file {shown} (sha256 {digest}) is in none of " + ", ".join(str(s) for s, _ in trusted)
        + ": refusing to load it (add its digest to an allow list, or turn the check off for development)"
    )


def check_model_file(
    path: Path | str, manifest: Path | str | None = None, allow_list: Path | str | None = None
) -> tuple[str, str]:
    """(digest, where it was trusted) for a trusted file; raises ModelCheckError otherwise.

    Only a check: never check a path and then load it by path (the file can change in
    between); load with maps.model_file.load_trusted_map, which checks and loads the same bytes.
    """
    return check_model_bytes(read_file_once(path, "model file"), manifest, allow_list)
