"""qcar_web: the quarter-car active-suspension test bed as a library (no Dash in here)."""
