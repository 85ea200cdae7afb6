"""Data package siege_mj.assets: the MJCF (mjcf/) and example files (examples/).

It installs under siege_mj by the package-dir mapping in pyproject.toml; this file makes it a
regular package, which the editable install needs to find it (siege_mj/resources.py reads it).
"""
