"""aibojax.learn"""
