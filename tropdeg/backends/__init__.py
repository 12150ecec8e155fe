"""Runners for external programs (gfan, ...): serialize, run, parse."""
