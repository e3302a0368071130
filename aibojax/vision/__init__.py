"""aibojax.vision"""
