"""The dashboard's view models: pure functions from a design and its runs to what the page
shows (no Dash import)."""
