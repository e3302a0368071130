"""aibojax.comm"""
