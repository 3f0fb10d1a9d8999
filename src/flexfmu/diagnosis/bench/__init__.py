"""Bench records (the clamped-arm rig of thesis 5.2): candidates, replay and the bench rule."""
