"""Plotly figures of the dashboard: pure functions of results to figure dicts, their handles
and what moves between two of them."""
