"""aibojax.localization"""
