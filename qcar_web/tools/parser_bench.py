"""Time and memory of every parser of user input on adversarial inputs at the size caps.

``python -m qcar_web.tools.parser_bench [--out bench-results/parsers.json] [--repeat 3]``

Each case is one hostile input at (or near) the largest size its route accepts: the ``.fis``
counts of the attack pass, a CSV header of 1.3 M empty columns, the dashboard's largest CSV
upload as rows (LF and CRLF), a data row of 1.3 M commas, 700 k comment lines, 64 kB design
files and lessons that nest or hold 5000-digit numbers, 2 MB callback bodies (nested, one
string, backslashes, 400 k short strings, doubled inputs), goals, the longest link with
pins.  For each: the best of ``--repeat`` wall times (s), the peak of Python's traced
allocations (MB, ``tracemalloc``: numpy's arrays included) while parsing, and the outcome (a
value, or the refusal's sentence).  The budget of the issue is 1 s and 50 MB per input;
this prints and records the figures, it does not judge them.
"""
from __future__ import annotations

import argparse
import base64
import json
import os
import time
import tracemalloc


def _cases():
    from ..controllers.fis import to_fis
    from ..controllers.fuzzy import Fuzzy
    from ..ui.server.dashreq import UPDATE
    from ..ui.viewmodels import dataview, designtools, lessons, state
    from ..validation import check_json_object

    fis = to_fis(Fuzzy())
    csv_rows = "t_s,force_n\n" + "".join(f"{k / 1000:.3f},1\n" for k in range(130_000))

    def upload(text):
        return "data:text/csv;base64," + base64.b64encode(text.encode()).decode()

    def design(body):
        return '{"format": "qcar-web-design", "params": ' + body + "}"

    client = _app_client()

    def update_body(text):
        """The server's whole guard (before_request), through the Flask test client."""
        resp = client.post(UPDATE, data=text, content_type="application/json")
        if resp.status_code >= 400:
            raise ValueError(f"{resp.status_code} {resp.get_json()['error']}")
        return resp.status_code

    from ..controllers.fuzzytext import decode
    from ..goals import parse_goal
    from ..record import parse_csv

    return [
        ("fis NumMFs=3e7", lambda: _fis(fis.replace("NumMFs=7", "NumMFs=3e7", 1))),
        ("fis NumMFs=1e18", lambda: _fis(fis.replace("NumMFs=7", "NumMFs=1e18", 1))),
        ("fis 2000 set lines", lambda: _fis(fis.replace(
            "MF1=", "MF1='A':'trimf',[0 1 2]\n" * 1999 + "MF1=", 1)[:20_000])),
        ("fis 20 kB one number", lambda: _fis(fis.replace("[-0.8 0.8]", "[-" + "9" * 19_000
                                                          + " 1]", 1)[:20_000])),
        ("csv 1.3 M empty header columns", lambda: dataview.decode_upload(
            upload("t," + "," * 1_300_000 + "\n0,0\n"))),
        ("csv 130 k rows (dashboard cap)", lambda: dataview.decode_upload(upload(csv_rows))),
        ("csv 1.4 MB of line breaks", lambda: parse_csv("\n" * 1_400_000)),
        ("csv 130 k CRLF rows", lambda: dataview.decode_upload(upload(
            csv_rows.replace("\n", "\r\n")[:1_400_000]))),
        ("csv a data row of 1.3 M commas", lambda: dataview.decode_upload(upload(
            "t_s,force_n\n0,1\n" + "," * 1_300_000 + "\n"))),
        ("csv 700 k comment lines", lambda: parse_csv("t_s,force_n\n" + "#\n" * 699_000
                                                      + "0,1\n0.001,2\n")),
        ("csv 5e-324 s step", lambda: parse_csv("t_s,force_n\n0,1\n5e-324,2\n1e-323,3\n")),
        ("design 64 kB of [", lambda: check_json_object("the file", design(
            "[" * 63_000), 64_000)),
        ("design 5000-digit number", lambda: state.import_design(design(
            '{"duration": 1' + "0" * 5000 + "}"))),
        ("design 64 kB of {\"a\":", lambda: check_json_object("the file", '{"a":' * 12_000
                                                             + "1" + "}" * 12_000, 64_000)),
        ("lesson 64 kB nested", lambda: lessons.parse_lesson('{"steps": ' + "[" * 60_000)),
        ("callback body 2 MB of [", lambda: update_body("[" * 2_000_000)),
        ("callback body 2 MB string", lambda: update_body(json.dumps(
            {"output": "time-cursor.value", "outputs": {"id": "time-cursor",
                                                        "property": "value"},
             "inputs": [{"id": "x", "property": "value", "value": "x" * 2_000_000}],
             "changedPropIds": []}))),
        ("callback body 2 MB of backslashes", lambda: update_body(
            '{"output": "' + "\\\\" * 1_000_000 + '"}')),
        ("callback body 400 k short strings", lambda: update_body(json.dumps(
            {"output": "time-cursor.value", "inputs": ["a"] * 400_000}))),
        ("callback body 60 k doubled inputs", lambda: update_body(json.dumps(
            {"output": "time-cursor.value", "outputs": {"id": "time-cursor",
                                                        "property": "value"},
             "inputs": [{"id": "x", "property": "value", "value": 1}] * 60_000,
             "changedPropIds": []}))),
        ("link 4000 chars of pins", lambda: designtools.pins_from_query(
            "?pins=" + "[" * 3990)),
        ("link 4000 chars of params", lambda: state.from_query("?" + "ll-gain=9&" * 399)),
        ("goal 300 chars of brackets", lambda: parse_goal("(" * 150 + ")" * 150)),
        ("goal 64 kB", lambda: parse_goal("attenuation_pct >= 35 and " * 2500)),
        ("fz-sets 1500 chars", lambda: decode("A_0_0_0~" * 187, 0.8, 4000.0)),
    ]


def _app_client():
    """A Flask test client of the dashboard, its state in a fresh private temp folder."""
    import tempfile

    tmp = tempfile.mkdtemp(prefix="qcar-parser-bench-")      # 0700
    for var, stem in (("QCAR_CACHE_DIR", "cache"), ("QCAR_JOBS_DIR", "jobs"),
                      ("QCAR_ROOMS_DIR", "rooms")):
        os.environ[var] = os.path.join(tmp, stem)
    os.environ.pop("REDIS_URL", None)
    from ..ui import create_app

    return create_app(background_callback_manager=None).server.test_client()


def _fis(text):
    from ..controllers.fis import read_fis

    return read_fis(text)


def measure(fn, repeat: int = 3) -> dict:
    """``{"s", "peak_mb", "outcome"}`` of ``fn()``: best wall time, peak traced memory."""
    best, outcome = float("inf"), ""
    for _ in range(repeat):
        t0 = time.perf_counter()
        try:
            value = fn()
            outcome = f"value: {type(value).__name__}"
        except ValueError as exc:
            outcome = f"refused: {str(exc)[:160]}"
        best = min(best, time.perf_counter() - t0)
    tracemalloc.start()
    try:
        fn()
    except ValueError:
        pass
    _, peak = tracemalloc.get_traced_memory()
    tracemalloc.stop()
    return {"s": round(best, 4), "peak_mb": round(peak / 1e6, 2), "outcome": outcome}


def main(argv=None) -> dict:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--out", default=os.path.join("bench-results", "parsers.json"))
    ap.add_argument("--repeat", type=int, default=3)
    args = ap.parse_args(argv)
    results = {}
    for name, fn in _cases():
        results[name] = measure(fn, args.repeat)
        r = results[name]
        print(f"{name:34s} {r['s']:8.4f} s {r['peak_mb']:8.2f} MB  {r['outcome'][:70]}")
    report = {"budget": {"s": 1.0, "mb": 50.0},
              "worst_s": max(r["s"] for r in results.values()),
              "worst_peak_mb": max(r["peak_mb"] for r in results.values()),
              "cases": results}
    os.makedirs(os.path.dirname(os.path.abspath(args.out)), exist_ok=True)
    with open(args.out, "w", encoding="utf-8") as fh:
        json.dump(report, fh, indent=2)
        fh.write("\n")
    return report


if __name__ == "__main__":
    main()
