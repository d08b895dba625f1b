"""Worker of tests/test_scenario_fuzz.py: runs ``blind validate`` and then ``blind inspect`` on each
scenario file named on stdin (one JSON line per file), as the command line runs them (``cli.main``),
and answers one JSON line each: exit codes, stderr, and the traceback of any exception that escaped.

It runs in its own process under a memory cap (``resource.setrlimit``, set by the test), so a
setting that allocates without bound fails here as a MemoryError instead of swapping the machine.
"""

import contextlib
import io
import json
import sys
import traceback

import matplotlib

matplotlib.use("Agg")

from blind_cli.cli import main  # noqa: E402


def run(argv: list[str]) -> dict:
    out, err = io.StringIO(), io.StringIO()
    code, escaped = 0, None
    sys.argv = ["blind", *argv]
    with contextlib.redirect_stdout(out), contextlib.redirect_stderr(err):
        try:
            main()
        except SystemExit as exc:
            code = exc.code if isinstance(exc.code, int) else (0 if exc.code is None else 1)
        except BaseException:  # what would have been a traceback on the user's terminal
            escaped = traceback.format_exc()
            code = 1
    return {"code": code, "stdout": out.getvalue(), "stderr": err.getvalue(), "traceback": escaped}


def serve() -> None:
    for line in sys.stdin:
        job = json.loads(line)
        answer = {"validate": run(["validate", job["path"]])}
        if answer["validate"]["code"] == 0:
            answer["inspect"] = run(["inspect", job["path"], "-o", job["out"]])
        print(json.dumps(answer), flush=True)


if __name__ == "__main__":
    serve()
