"""Offscreen GL choice: only a backend whose library exists, never over the user's."""

import ctypes.util

from aibojax import gl


def test_picks_a_present_library_and_respects_the_user(monkeypatch):
    monkeypatch.delenv("MUJOCO_GL", raising=False)
    monkeypatch.setattr(ctypes.util, "find_library",
                        lambda name: "libOSMesa.so.8" if name == "OSMesa" else None)
    assert gl.choose_offscreen_gl() == "osmesa"
    monkeypatch.setenv("MUJOCO_GL", "glfw")
    assert gl.choose_offscreen_gl() == "glfw"


def test_no_library_leaves_mujoco_gl_unset(monkeypatch):
    monkeypatch.delenv("MUJOCO_GL", raising=False)
    monkeypatch.setattr(ctypes.util, "find_library", lambda name: None)
    assert gl.choose_offscreen_gl() is None
    import os

    assert "MUJOCO_GL" not in os.environ
