"""Component ids of the dashboard: every id the layout and the callbacks use is defined
here and nowhere else.

Plain string ids name the single components (``controller``, ``attenuation``, the graphs:
ids named by earlier issues keep their spelling).  The tunable parameters use Dash
pattern-matching ids, so that one callback serves all of them:

- :func:`param_id` ``{"type": "param", "name": pid}``: the control holding the value
  (a slider with its entry box, a number box, or radio items);
- :func:`log_slider_id` ``{"type": "param-log", "name": pid}``: the log10 slider that drives
  a log-scale parameter's number box;
- :func:`param_box_id` ``pid``: the element around one parameter's label and control, so a
  parameter is still found at ``#<pid>`` (``#smc-epsilon``) in the page.

``pid`` is the parameter's one id of :mod:`qcar_web.params` (also its URL query name).
No Dash import here: :mod:`.views` uses these ids too.  Pass ``dash.ALL`` as ``pid`` for
the wildcard; :func:`dom_id` gives the id a pattern-matching component carries in the page.
"""
from __future__ import annotations

import json

CONTROLLER = "controller"
URL = "url"
DESIGN_STORE = "design-store"
#: The browser's gate of slider drags (:mod:`.throttle`): whether an answer is outstanding.
DRAG_GATE = "drag-gate"
#: The design the parameter notes follow: the store once a drag has settled (:mod:`.throttle`).
NOTES_TRIGGER = "notes-trigger"
#: The browser's state bookkeeping (:mod:`.state_sync`, ``assets/state_sync.js``): the
#: parameters' table it validates with, a change it hands to the server's state callback,
#: the URL search it wrote itself, and the URL searches it did not write (what the state
#: callback, the pins, the room and the lesson read a link from).
SYNC_SPEC = "sync-spec"
SYNC_HANDOFF = "sync-handoff"
SYNC_WRITTEN = "sync-written"
PAGE_SEARCH = "page-search"
#: The design the Compare tab follows (the store, copied only while the tab is shown) and the
#: permalink the QR code follows (passed on only while it is shown).
COMPARE_DESIGN = "compare-design"
QR_LINK = "qr-link"
#: The design while the fuzzy controller is selected (and once when it is left): the fuzzy
#: designer's copy of the store, written in the page (assets/state_sync.js ``onFuzzy``).
FUZZY_DESIGN = "fuzzy-design"
NOTICE = "notice"
ATTENUATION = "attenuation"
ATTENUATION_VALUE = "attenuation-value"
#: The current limit's upper bound on attenuation ("NN.N %"), its lower bound (what a force
#: respecting the limit on its own path reaches) and their live explanation.
CEILING = "ceiling"
LOWER_BOUND = "lower-bound"
WHY = "why"
#: The *why* box's summary (its clicks open and close it) and its lines, computed only
#: while it is open.
WHY_SUMMARY = "why-summary"
WHY_LIST = "why-list"
#: The design the *why* box's lines follow: the store, copied only while the box is open
#: (assets/state_sync.js ``why``).
WHY_DESIGN = "why-design"
#: The page's search as the pins, the lesson and the room follow it: passed on only when it
#: (or the one before it) carries their keys (assets/state_sync.js ``searchFor``), so a
#: plain link or a page load costs them no request.
PINS_SEARCH = "pins-search"
LESSON_SEARCH = "lesson-search"
ROOM_SEARCH = "room-search"
#: The room's store as its bar follows it (passed on while there is a room, and once after).
ROOM_SHOWN = "room-shown"
#: The pins as the figures follow them: passed on once the page holds a design (the local
#: store's first write on load draws nothing by itself).
PINS_SHOWN = "pins-shown"
#: The fuzzy sets graph's relayouts that moved a shape (its autosize on load is none).
FUZZY_SETS_MOVE = "fuzzy-sets-move"
LOOP_GRAPH = "loop-graph"
RESPONSE_GRAPH = "response-graph"
CURRENT_GRAPH = "current-graph"
DETAIL_GRAPH = "detail-graph"
DETAIL_BOX = "detail-box"
#: Whether the detail box is on screen (a boolean the page writes, assets/onscreen.js:
#: the figures callback draws the detail only while it is true; true until observed), and
#: the moment it last came on screen (the figures callback's input that draws it then).
DETAIL_ON_SCREEN = "detail-on-screen"
DETAIL_SHOWN = "detail-shown"
#: The signatures of the figures the Tune tab's graphs show (``{"loop": sig, ...}``,
#: :mod:`.figpatch`): the figures callback reads them and sends Patches where it can.
FIGURE_SIGNATURES = "figure-signatures"
EXTRA_TRACES = "extra-traces"
RESET = "reset"
EXPORT_JSON = "export-json"
EXPORT_CSV = "export-csv"
DOWNLOAD_JSON = "download-json"
DOWNLOAD_CSV = "download-csv"
UPLOAD = "upload-design"
PERMALINK = "permalink"
#: The Export menu (an html.Details), its buttons (one per file of ui/downloads.EXPORTS), the
#: one download they share and the line saying why an export could not be made.
EXPORT_MENU = "export-menu"
EXPORT_PYTHON = "export-python"
EXPORT_NOTEBOOK = "export-notebook"
EXPORT_MATLAB = "export-matlab"
EXPORT_C = "export-c"
DOWNLOAD_EXPORT = "download-export"
EXPORT_STATUS = "export-status"
#: The permalink's QR code: the button that shows and hides it, the box holding it and the
#: image (drawn only while shown).
QR_TOGGLE = "qr-toggle"
QR_BOX = "qr-box"
QR_IMAGE = "qr-image"
TABS = "tabs"
TAB_TUNE, TAB_COMPARE, TAB_STUDIES = "tune", "compare", "studies"
#: The Data tab: a measured record beside the simulated run (``ui/viewmodels/dataview.py``).
TAB_DATA = "data"
#: The "Controller in the loop" tab (software and hardware in the loop, ui/panels/inloop_tab.py).
TAB_INLOOP = "inloop"
INLOOP_RUN = "inloop-run"
INLOOP_CANCEL = "inloop-cancel"
INLOOP_PROGRESS_BOX = "inloop-progress-box"
INLOOP_PROGRESS = "inloop-progress"
INLOOP_PROGRESS_TEXT = "inloop-progress-text"
INLOOP_SUMMARY = "inloop-summary"
INLOOP_GRAPH = "inloop-graph"
INLOOP_HIL_BOX = "inloop-hil-box"
INLOOP_PORT = "inloop-port"
INLOOP_HIL_RUN = "inloop-hil-run"
INLOOP_HIL_SUMMARY = "inloop-hil-summary"
INLOOP_HIL_GRAPH = "inloop-hil-graph"
DATA_UPLOAD = "data-upload"
DATA_ALIGN = "data-align"
DATA_CAPTION = "data-caption"
DATA_GRAPH = "data-graph"
DATA_TABLE = "data-table"
#: The design the Data tab last showed (set only while the tab is on screen).
DATA_DESIGN = "data-design"
#: The upload as the Data tab reads it: ``{"contents", "filename"}``, or ``{"too_large_bytes",
#: "filename"}`` for a file over the cap (kept in the browser, ``assets/datatab.js``).
DATA_RECORD = "data-record"
#: The cap the browser checks an upload against (``{"max_bytes"}``).
DATA_LIMITS = "data-limits"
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
#: Around the study's graph: class ``study-stale`` while it is not the study asked for.
STUDY_GRAPH_BOX = "study-graph-box"
STUDY_SUMMARY = "study-summary"
STUDY_INVALID = "study-invalid"
STUDY_APPLY = "study-apply"
#: The auto-tune's bound on the time at the current limit (%) and the row holding it.
STUDY_MAX_AT_LIMIT = "study-max-at-limit"
STUDY_TUNE_ROW = "study-tune-row"
#: The robustness study's requirements: a current limit (A), an attenuation (%), their row.
STUDY_REQ_CURRENT = "study-req-current"
STUDY_REQ_ATTENUATION = "study-req-attenuation"
STUDY_REQ_ROW = "study-req-row"
#: What a click on a study point applies (the view's ``targets``).
STUDY_TARGETS = "study-targets"
#: The Compare tab's line naming the scenario it compared.
COMPARE_CAPTION = "compare-caption"

#: The classroom (:mod:`.classroom`): the page's root, the controls' sidebar (a drawer in
#: presentation mode) and its toggle, the presentation-mode switch (``view=present``).
APP = "app"
SIDEBAR = "sidebar"
#: The page's main region (the results): the first skip link's target.
MAIN = "results"
#: The skip links at the top of the page (to the results, to the controls).
SKIP_LINKS = "skip-links"
DRAWER_TOGGLE = "drawer-toggle"
PRESENT_TOGGLE = "present-toggle"
#: The car in motion (:mod:`.animation`, ``assets/animation.js``): the drawing, play/pause,
#: playback speed, the scrub slider, and the store holding the run for the browser.
CAR_ANIMATION = "car-animation"
ANIM_PLAY = "anim-play"
ANIM_SPEED = "anim-speed"
ANIM_TIME = "anim-time"
ANIM_STORE = "anim-store"
#: The class room (:mod:`.rooms`): opening, joining and leaving, the room's bar (its code,
#: join link and QR code), the teacher's push and board, the student's name and submit, the
#: poll, the session's room store and the status line.
ROOM_ENTRY = "room-entry"
ROOM_CREATE = "room-create"
ROOM_CODE = "room-code"
ROOM_JOIN = "room-join"
ROOM_LEAVE = "room-leave"
ROOM_BAR = "room-bar"
ROOM_TITLE = "room-title"
ROOM_INFO = "room-info"
ROOM_LINK = "room-link"
ROOM_QR = "room-qr"
ROOM_TEACHER = "room-teacher"
ROOM_PUSH = "room-push"
ROOM_BOARD = "room-board"
ROOM_STUDENT = "room-student"
ROOM_NAME = "room-name"
ROOM_SUBMIT = "room-submit"
ROOM_POLL = "room-poll"
ROOM_STORE = "room-store"
ROOM_STATUS = "room-status"
#: Guided lessons (:mod:`.lessons`, ``lesson=N&step=K`` in the link): the lesson's bar, its
#: title, the step's place and text, back / next, and the step last applied.
LESSON_BAR = "lesson-bar"
LESSON_TITLE = "lesson-title"
LESSON_STEP = "lesson-step"
LESSON_TEXT = "lesson-text"
LESSON_PREV = "lesson-prev"
LESSON_NEXT = "lesson-next"
LESSON_STORE = "lesson-store"
#: A step's goal (:mod:`qcar_web.goals`): its box, its text, its live status (``data-met``
#: ``"true"``/``"false"``), the comparisons in words, the hints shown so far and their button,
#: and the store the page writes after each figures answer while a lesson is open.
LESSON_GOAL_BOX = "lesson-goal-box"
LESSON_GOAL = "lesson-goal"
LESSON_GOAL_STATUS = "lesson-goal-status"
LESSON_GOAL_PARTS = "lesson-goal-parts"
LESSON_HINT = "lesson-hint"
LESSON_HINT_BUTTON = "lesson-hint-button"
LESSON_GOAL_TRIGGER = "lesson-goal-trigger"
#: The narrowed ("basics") view (``show=ll-gain.road-freq`` in the link): its bar and the link
#: out of it.
NARROW_BAR = "narrow-bar"
NARROW_TEXT = "narrow-text"
NARROW_ALL = "narrow-all"
#: The teacher's live view (:mod:`.classlive`): its poll, what the page last reported or saw,
#: the class grid and its sort, pacing (hold the class at a step; the step a student's page
#: is held at), the snapshot and its scatter, and the grid's load buttons (pattern-matching).
ROOM_LIVE_POLL = "room-live-poll"
ROOM_LIVE_STORE = "room-live-store"
ROOM_CLASS_GRID = "room-class-grid"
ROOM_GRID_SORT = "room-grid-sort"
ROOM_LOCK = "room-lock"
ROOM_LOCK_STORE = "room-lock-store"
ROOM_SNAPSHOT = "room-snapshot"
ROOM_SCATTER = "room-scatter"
ROOM_SCATTER_NAMES = "room-scatter-names"
ROOM_LOAD_STUDENT = "room-load-student"
#: The room's challenge: the goal the teacher types, the board's ranking, the button.
ROOM_CHALLENGE = "room-challenge"
ROOM_RANK = "room-rank"
ROOM_CHALLENGE_SET = "room-challenge-set"
#: The teacher's pick of a submission and the button that loads it.
ROOM_PICK = "room-pick"
ROOM_LOAD = "room-load"
#: The sentence beside the join box (a refused join, a room that closed), beside the submit
#: button (the submit's outcome), the teacher's remove button and recovery link (shown once),
#: and the note of a page no phone can reach (loopback, no public URL).
ROOM_JOIN_STATUS = "room-join-status"
ROOM_SUBMIT_STATUS = "room-submit-status"
ROOM_REMOVE = "room-remove"
ROOM_RECOVERY = "room-recovery"
ROOM_ADDRESS_NOTE = "room-address-note"
#: The room's own lesson (:meth:`.rooms.Rooms.set_lesson`): the teacher's upload, the file as
#: the page passes it on (the browser keeps back one far over the cap), the sentence beside the
#: upload and the button that removes the lesson; every member's lesson choice (the shipped
#: lessons and the room's), its button and sentence, and the room's lesson version last seen;
#: the cap the browser checks the file against (``{"max_bytes"}``, as :data:`DATA_LIMITS`).
ROOM_LESSON_UPLOAD = "room-lesson-upload"
ROOM_LESSON_FILE = "room-lesson-file"
ROOM_LESSON_LIMITS = "room-lesson-limits"
ROOM_LESSON_UPLOAD_STATUS = "room-lesson-upload-status"
ROOM_LESSON_REMOVE = "room-lesson-remove"
ROOM_LESSON_CHOICE = "room-lesson-choice"
ROOM_LESSON_OPEN = "room-lesson-open"
ROOM_LESSON_STATUS = "room-lesson-status"
ROOM_LESSON_STORE = "room-lesson-store"

#: The fuzzy designer (Tune tab, fuzzy controller): its box, the sets graph with draggable
#: breakpoints, the F(e) map, the sets and rules grids, the rule viewer and its time cursor,
#: the .fis download/upload, its message line, and the store of its edits ({param: value}).
FUZZY_BOX = "fuzzy-designer"
FUZZY_SETS_GRAPH = "fuzzy-sets-graph"
FUZZY_MAP_GRAPH = "fuzzy-map-graph"
FUZZY_SETS_GRID = "fuzzy-sets-grid"
FUZZY_RULES_GRID = "fuzzy-rules-grid"
FUZZY_RULE_VIEW = "fuzzy-rule-view"
TIME_CURSOR = "time-cursor"
TIME_CURSOR_BOX = "time-cursor-box"
#: Sink of the clientside callback that draws the time cursor on the run's graphs.
TIME_CURSOR_SINK = "time-cursor-sink"
FUZZY_EXPORT_FIS = "fuzzy-export-fis"
FUZZY_DOWNLOAD_FIS = "fuzzy-download-fis"
FUZZY_UPLOAD_FIS = "fuzzy-upload-fis"
FUZZY_MESSAGE = "fuzzy-message"
FUZZY_EDIT = "fuzzy-edit"
FUZZY_ADD_RULE = "fuzzy-add-rule"
FUZZY_REMOVE_RULE = "fuzzy-remove-rule"
#: Add a set beside the sets grid's selected row, remove the selected set.
FUZZY_ADD_SET = "fuzzy-add-set"
FUZZY_REMOVE_SET = "fuzzy-remove-set"
#: The rule viewer's lines: e at the cursor's instant and each fired rule with its strength.
FUZZY_FIRED = "fuzzy-fired"

#: Designing on the plots (issue 13): the loop view selector, the handle shapes drawn and
#: the click targets of the loop graph, a handle move filtered in the page, the linked
#: cursor's sink, the requirements' panel and scorecard, undo/redo, pinned designs.
LOOP_VIEW = "loop-view"
#: The Tune tab's container, and the toggle that puts the loop view where the run's graphs
#: are (one click on a screen too low for both; on a wide screen the loop view is beside them).
TUNE = "tune"
LOOP_HERE = "loop-here"
LOOP_TOOLS = "loop-tools"
HANDLE_MOVE = "handle-move"
CURSOR_SINK = "cursor-sink"
#: The loop graph's keyboard handles (one focusable slider per handle shape, drawn by
#: assets/handle_keys.js), the line announcing a moved handle, the sink of their callback.
HANDLE_KEYS = "handle-keys"
HANDLE_ANNOUNCE = "handle-announce"
HANDLE_KEYS_SINK = "handle-keys-sink"
#: The loop and the readout in words for a screen reader (ui/viewmodels/describe.py), a live region.
LOOP_DESCRIPTION = "loop-description"
#: The keyboard shortcuts dialog (ui/viewmodels/shortcuts.py, assets/shortcuts.js), its title, its
#: close button and the header's button that opens it.
SHORTCUTS_DIALOG = "shortcuts-dialog"
SHORTCUTS_TITLE = "shortcuts-title"
SHORTCUTS_CLOSE = "shortcuts-close"
SHORTCUTS_OPEN = "shortcuts-open"
REQUIREMENTS_PANEL = "panel-requirements"
SCORECARD = "scorecard"
UNDO = "undo"
REDO = "redo"
HISTORY_STORE = "history-store"
PIN_DESIGN = "pin-design"
PINS = "pins"
PINS_STORE = "pins-store"
PINS_LINK = "pins-link"
PIN_NOTICE = "pin-notice"
DOWNLOAD_PIN = "download-pin"
#: ``type`` of the pattern-matching ids of one pin's name box and buttons; their ``name`` is
#: the pin's slot (0 to 5), the key every pattern id of the page has.
PIN_NAME, PIN_LOAD, PIN_EXPORT, PIN_REMOVE = "pin-name", "pin-load", "pin-export", "pin-remove"
PIN_ROW = "pin-row"
#: Each pin's readout against the live design (redrawn with the design).
PIN_DELTAS = "pin-deltas"


def pin_id(kind: str, index) -> dict:
    """Id of pin ``index``'s control of ``kind`` (:data:`PIN_NAME`...; ``dash.ALL``)."""
    return {"type": kind, "name": index}


#: The scenario rows shown only for some roads.
ROW_CAM, ROW_BUMP, ROW_ISO = "row-cam", "row-bump", "row-iso"

#: ``type`` of the pattern-matching ids of the parameter controls and of the log10 sliders.
PARAM = "param"
PARAM_LOG = "param-log"


def param_id(pid) -> dict:
    """Id of the control holding parameter ``pid``'s value (``dash.ALL``: every parameter)."""
    return {"type": PARAM, "name": pid}


PARAM_NOTE = "param-note"


def note_id(pid) -> dict:
    """Id of the text that says why parameter ``pid`` has no visible effect (``dash.ALL``)."""
    return {"type": PARAM_NOTE, "name": pid}


def note_box_id(pid: str) -> str:
    """Id of the element around that text: ``<param id>-note`` (``smc-epsilon-note``)."""
    return f"{pid}-note"


def tip_id(pid: str) -> str:
    """Id of the explanation of parameter ``pid`` (its "?" toggletip): ``<param id>-tip``."""
    return f"{pid}-tip"


def param_play_id(pid: str) -> str:
    """Id of the button that steps parameter ``pid`` through its range: ``<param id>-play``."""
    return f"{pid}-play"


def log_slider_id(pid) -> dict:
    """Id of the log10 slider that drives the number box of log-scale parameter ``pid``."""
    return {"type": PARAM_LOG, "name": pid}


def param_box_id(pid: str) -> str:
    """Id of the element around parameter ``pid``'s label and control: the parameter id."""
    return pid


def panel_id(key: str) -> str:
    """Id of the parameter panel of controller ``key`` (or ``"scenario"``)."""
    return f"panel-{key}"


def dom_id(cid) -> str:
    """The id a component with id ``cid`` has in the page (and in Dash's answers).

    A string stays as it is; a dict becomes Dash's compact JSON with sorted keys, e.g.
    ``{"name":"lq-r","type":"param"}`` (what ``dash._utils.stringify_id`` does).
    """
    if not isinstance(cid, dict):
        return cid
    return "{" + ",".join(f"{json.dumps(k)}:{json.dumps(cid[k])}" for k in sorted(cid)) + "}"

