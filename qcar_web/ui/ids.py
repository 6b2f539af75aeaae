"""Component ids of the dashboard, defined once.

Every tunable parameter's control has the parameter's own id (``qcar_web.params``); a
log-scale parameter's control is a number box with that id, driven by a log10 slider whose
id is :func:`log_slider_id`.
"""

CONTROLLER = "controller"
URL = "url"
DESIGN_STORE = "design-store"
NOTICE = "notice"
ATTENUATION = "attenuation"
READOUT = "readout"
LOOP_GRAPH = "loop-graph"
RESPONSE_GRAPH = "response-graph"
CURRENT_GRAPH = "current-graph"
DETAIL_GRAPH = "detail-graph"
EXTRA_TRACES = "extra-traces"
RESET = "reset"
EXPORT_JSON = "export-json"
EXPORT_CSV = "export-csv"
DOWNLOAD_JSON = "download-json"
DOWNLOAD_CSV = "download-csv"
UPLOAD = "upload-design"
PERMALINK = "permalink"
TABS = "tabs"
COMPARE_RUN = "compare-run"
COMPARE_TABLE = "compare-table"
COMPARE_GRAPH = "compare-graph"
STUDY_KIND = "study-kind"
STUDY_LOW = "study-low"
STUDY_HIGH = "study-high"
STUDY_POINTS = "study-points"
STUDY_RANGE_ROW = "study-range-row"
STUDY_HINT = "study-hint"
STUDY_RUN = "study-run"
STUDY_CANCEL = "study-cancel"
STUDY_PROGRESS_BOX = "study-progress-box"
STUDY_PROGRESS = "study-progress"
STUDY_PROGRESS_TEXT = "study-progress-text"
STUDY_NOTE = "study-note"
STUDY_GRAPH = "study-graph"
STUDY_SUMMARY = "study-summary"
STUDY_INVALID = "study-invalid"


def panel_id(key: str) -> str:
    """Id of the parameter panel of controller ``key`` (or ``"scenario"``)."""
    return f"panel-{key}"


def log_slider_id(param_id: str) -> str:
    """Id of the log10 slider that drives the number box of a log-scale parameter."""
    return f"{param_id}-log"
