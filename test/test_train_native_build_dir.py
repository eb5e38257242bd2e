"""The native step's build folder is one per torch install: a second virtual environment does not
share (and so rebuild, ~30 s, at each switch) the first one's build, and is_built() is true only
for a build this install can load without compiling."""

from __future__ import annotations

import torch

from actionmap_teleop.train import native


def test_another_torch_install_gets_its_own_build_folder(monkeypatch) -> None:
    here = native.build_dir()
    assert here == native.build_dir()  # stable
    monkeypatch.setattr(torch, "__file__", "/elsewhere/.venv/lib/python3.11/site-packages/torch/__init__.py")
    assert native.build_dir() != here and native.build_dir().parent == here.parent
