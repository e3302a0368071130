"""aibojax.sim"""
