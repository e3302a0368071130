"""aibojax.io"""
