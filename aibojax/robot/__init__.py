"""aibojax.robot"""
