"""The dashboard in Dash: the layout and every callback, each thin (validate, call a view
model, build figures)."""
