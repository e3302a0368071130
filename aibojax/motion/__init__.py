"""aibojax.motion"""
