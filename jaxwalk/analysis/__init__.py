"""Gait analysis and output: gait events, strides and cycle averages against human data
(gait), the robustness table (evaluate), the HTML report, offscreen rendering and the demo."""
