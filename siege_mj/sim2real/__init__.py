"""Sim-to-real tools: trajectory logs, open-loop replay, calibration and the robustness gap."""
