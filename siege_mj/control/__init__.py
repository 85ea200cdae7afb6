"""Scripted controllers that drive the pursuers from the task state (the Traditional baseline)."""
