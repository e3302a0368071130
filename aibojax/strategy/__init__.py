"""aibojax.strategy"""
