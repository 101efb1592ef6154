"""Diagnosis: a window analysed per channel, each bearing diagnosed on its own channels, shared
lines attributed, whole records analysed (docs/analysis.md, steps 7-9)."""
