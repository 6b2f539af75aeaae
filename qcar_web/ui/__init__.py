"""The Dash tuning dashboard: layout, callbacks, figures and URL/JSON state.

``create_app()`` builds the app; everything numeric comes from :mod:`qcar_web` and the
parameter registry :mod:`qcar_web.params`.
"""
from __future__ import annotations


def create_app(**dash_kwargs):
    """Build the dashboard's ``dash.Dash`` app (layout + callbacks); kwargs go to ``Dash``."""
    import dash

    from . import callbacks, layout

    app = dash.Dash(__name__, title="Quarter-car active suspension",
                    assets_folder=layout.ASSETS_FOLDER, **dash_kwargs)
    app.layout = layout.build_layout()
    callbacks.register(app)
    return app


__all__ = ["create_app"]
