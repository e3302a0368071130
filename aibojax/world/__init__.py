"""aibojax.world"""
