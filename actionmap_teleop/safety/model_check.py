"""Only model files whose SHA-256 is trusted are ever loaded.

A TorchScript file is code: `torch.jit.load` runs what is in it. Before the mapper loads
a map it hashes the file and looks the digest up in

- the bundled manifest, models/MANIFEST.json: {"format": 1, "files": {"scn.pt":
  {"sha256": "<hex of the file bytes>", ...}, ...}}, and
- an optional user allow list: a file in the same JSON format, or `sha256sum` output
  ("<hex>  <name>" per line; # comments and blank lines ignored).

A match on the digest is enough (the name does not matter: a copy of scn.pt elsewhere is
as good as scn.pt). Anything else is refused with a ModelCheckError (a ValueError, so the
node exits with "cannot start").
"""

from __future__ import annotations

import hashlib
import json
import re
from pathlib import Path

from actionmap_teleop.resources import package_file

MANIFEST_NAME = "MANIFEST.json"
MANIFEST_FORMAT = 1
_HEX = re.compile(r"^[0-9a-f]{64}$")


class ModelCheckError(ValueError):
    pass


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
    path = Path(path)
    if not path.is_file():
        raise FileNotFoundError(f"model allow list {path} does not exist")
    text = path.read_text()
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


def check_model_file(
    path: Path | str, manifest: Path | str | None = None, allow_list: Path | str | None = None
) -> tuple[str, str]:
    """(digest, where it was trusted) for a trusted file; raises ModelCheckError otherwise.

    `manifest` None means the bundled models/MANIFEST.json; `allow_list` None means none.
    """
    path = Path(path)
    if not path.is_file():
        raise FileNotFoundError(f"model file {path} does not exist")
    sources = []
    manifest = Path(manifest) if manifest else bundled_manifest()
    if manifest is not None:
        sources.append(manifest)
    if allow_list:
        sources.append(Path(allow_list))
    if not sources:
        raise ModelCheckError(
            f"cannot verify {path}: no models/{MANIFEST_NAME} is installed and no allow list was given"
        )
    trusted = [(source, read_digests(source)) for source in sources]  # a broken list is an error, always
    digest = sha256_file(path)
    for source, digests in trusted:
        if digest in digests:
            return digest, f"{source} ({digests[digest]})"
    raise ModelCheckError(
        f"model file {path} (sha256 {digest}) is in none of " + ", ".join(map(str, sources))
        + ": refusing to load it (add its digest to an allow list, or turn the check off for development)"
    )
