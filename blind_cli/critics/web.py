"""A person in a web browser as the critic (paper Alg. 1 lines 5 and 8, with a real human).

The critic serves one local page on 127.0.0.1 (a random free port unless ``port`` is set; the
address is printed, and opened in the user's browser when there is a display): the 3-D view of
each proposal (:mod:`blind_cli.viz.html`, the same renderer as the offline file), play and scrub,
the strip and the table of segments (what the robot knew, remarks), and the answer: click a
segment (its number in the view or the strip, or its row's buttons) to mark it bad, again for
good; ``Accept`` or ``Reject``; keys ``b``/``g`` (mark the current segment), ``←``/``→``, ``a``,
``r``, space, ``?``. The answer goes back to Algorithm 1 as the critique; a trajectory through
the sensed map is accepted only after a confirmation; unlabelled segments of a rejection count as
good (the button says how many).

The session lives in this process, not in the page: the proposal, the labels given so far and
the clock survive a reload (or a second tab). The page is served with its script and style
inline, so nothing is fetched from the network at view time. The URL carries a random token that
every request must repeat, so another web page in the same browser cannot post answers.
Every click is recorded with its time (:class:`~blind_cli.contracts.Response`).
"""

from __future__ import annotations

import json
import os
import secrets
import sys
import threading
import time
from http.server import BaseHTTPRequestHandler, ThreadingHTTPServer
from urllib.parse import parse_qs, urlparse

import numpy as np
from pydantic import Field
from rich.console import Console

from blind_cli.critics.person import Answer, Clock, PersonCritic, Proposal, page_extra
from blind_cli.errors import BlindError


class CriticTimeout(BlindError):
    """No answer came from the page within the critic's ``timeout_s``."""


class _Session:
    """What the page and the critic share, under one lock: the proposal on show and its answer."""

    def __init__(self, token: str):
        self.token = token
        self.lock = threading.Lock()
        self.status = "waiting"  # waiting | proposal | done
        self.id = 0  # the proposal on show (0: none yet)
        self.view: dict | None = None
        self.units = 0
        self.confirm: str | None = None
        self.draft: list[bool | None] = []
        self.clock: Clock | None = None
        self.answer: dict | None = None
        self.answered = threading.Event()
        self.told = ""
        self.header = ""
        self.message = ""

    def state(self, have: int | None) -> dict:
        with self.lock:
            out = {
                "status": self.status,
                "id": self.id,
                "told": self.told,
                "session": self.header,
                "message": self.message,
            }
            if self.status == "proposal":
                if self.clock is None:  # the first time a page shows it: the person's clock starts
                    self.clock = Clock()
                    self.clock.note("page", "shown")
                elif have != self.id:
                    self.clock.note("page", "reloaded")
                if have != self.id:
                    out["view"] = self.view
                out["draft"] = list(self.draft)
            return out

    def started_clock(self) -> Clock:
        """The person's clock; it starts at the first answer if no page asked for the state first (a script)."""
        if self.clock is None:
            self.clock = Clock()
        return self.clock

    def label(self, body: dict) -> dict:
        with self.lock:
            self._check(body)
            unit, good = body.get("unit"), body.get("good")
            if not isinstance(unit, int) or not 0 <= unit < self.units or not isinstance(good, bool):
                raise ValueError(f"expected a segment 0..{self.units - 1} and good true/false, got {body}")
            self.draft[unit] = good
            self.started_clock().note(f"segment {unit + 1}", "good" if good else "bad", decision=not good)
            return {"ok": True}

    def submit(self, body: dict) -> dict:
        with self.lock:
            self._check(body)
            accepted = body.get("accepted")
            if not isinstance(accepted, bool):
                raise ValueError("expected accepted true/false")
            if accepted and self.confirm and body.get("confirmed") is not True:
                raise ValueError("this trajectory passes through the sensed map: accepting it needs confirmed: true")
            labels = [True] * self.units
            if not accepted:
                given = body.get("labels")
                if not (
                    isinstance(given, list) and len(given) == self.units and all(isinstance(v, bool) for v in given)
                ):
                    raise ValueError(f"expected labels: {self.units} booleans")
                labels = given
            self.started_clock().note(
                "verdict",
                ("accept" + (" (confirmed)" if self.confirm else "")) if accepted else "reject",
                decision=True,
            )
            self.answer = {"accepted": accepted, "labels": labels}
            self.status, self.view = "waiting", None
            self.answered.set()
            return {"ok": True}

    def _check(self, body: dict) -> None:
        if self.status != "proposal" or body.get("id") != self.id:
            raise LookupError(
                f"proposal {body.get('id')} is not the one on show ({self.id if self.status == 'proposal' else 'none'})"
            )


def _handler(session: _Session, page: str):
    prefix = f"/s/{session.token}"

    class Handler(BaseHTTPRequestHandler):
        def log_message(self, *args):  # the terminal belongs to the person, not to an access log
            pass

        def _send(self, code: int, body: str, kind: str = "application/json") -> None:
            data = body.encode("utf-8")
            self.send_response(code)
            self.send_header("Content-Type", f"{kind}; charset=utf-8")
            self.send_header("Content-Length", str(len(data)))
            self.send_header("Cache-Control", "no-store")
            self.end_headers()
            self.wfile.write(data)

        def do_GET(self):
            url = urlparse(self.path)
            if url.path in (prefix, prefix + "/"):
                self._send(200, page, "text/html")
            elif url.path == prefix + "/api/state":
                have = parse_qs(url.query).get("have", [None])[0]
                self._send(200, json.dumps(session.state(int(have) if have and have.isdigit() else None)))
            else:
                self._send(404, "<p>Not here: open the address blind printed in the terminal.</p>", "text/html")

        def do_POST(self):
            url = urlparse(self.path)
            action = {prefix + "/api/label": session.label, prefix + "/api/answer": session.submit}.get(url.path)
            if action is None:
                self._send(404, json.dumps({"error": "no such endpoint"}))
                return
            try:
                length = min(int(self.headers.get("Content-Length") or 0), 1 << 20)
                body = json.loads(self.rfile.read(length) or b"{}")
                if not isinstance(body, dict):
                    raise ValueError("expected a JSON object")
                self._send(200, json.dumps(action(body)))
            except LookupError as exc:
                self._send(409, json.dumps({"error": str(exc)}))
            except ValueError as exc:
                self._send(400, json.dumps({"error": str(exc)}))

    return Handler


class WebCritic(PersonCritic):
    """A person judges each proposal on a local web page and answers there."""

    interface = "web"
    pictures_first = False  # the page is the view; the files are written after the answer

    class Options(PersonCritic.Options):
        port: int = Field(default=0, ge=0, le=65535, description="port on 127.0.0.1 (0: a random free one)")
        open_browser: bool = Field(
            default=True, description="open the page in the user's browser (when there is a display)"
        )
        timeout_s: float | None = Field(
            default=None, gt=0, description="give up waiting for an answer after this long (s)"
        )

    options: WebCritic.Options  # PersonCritic.__init__ sets it; its own Options

    def __init__(self, options: WebCritic.Options | None = None, *, console: Console | None = None):
        super().__init__(options)
        self._console = console
        self._server: ThreadingHTTPServer | None = None
        self.session = _Session(secrets.token_urlsafe(12))

    @property
    def console(self) -> Console:
        return self._console if self._console is not None else Console(highlight=False, stderr=True)

    # --- the server ----------------------------------------------------------------------------
    def start(self) -> str:
        """Serve the page (once) and return its address."""
        if self._server is None:
            from blind_cli.viz.html import page

            handler = _handler(self.session, page(None, api=f"/s/{self.session.token}", title="blind: your critique"))
            self._server = ThreadingHTTPServer(("127.0.0.1", self.options.port), handler)
            self._server.daemon_threads = True
            threading.Thread(target=self._server.serve_forever, name="blind-web-critic", daemon=True).start()
            url = self.url
            self.console.print(f"browser critic: open [link={url}]{url}[/link]", soft_wrap=True)
            if self.options.open_browser and _has_display():
                import webbrowser

                webbrowser.open(url, new=2)
        return self.url

    @property
    def url(self) -> str:
        if self._server is None:
            raise BlindError("the browser critic is not serving yet")
        return f"http://127.0.0.1:{self._server.server_address[1]}/s/{self.session.token}/"

    def close(self, message: str = "The session is over: you may close this page.") -> None:
        """Tell the page the session is over and stop serving."""
        with self.session.lock:
            self.session.status, self.session.message = "done", message
        if self._server is not None:
            time.sleep(1.2)  # one more poll of the page sees "done"
            self._server.shutdown()
            self._server.server_close()
            self._server = None

    def __enter__(self):
        return self

    def __exit__(self, *exc):
        self.close()

    # --- PersonCritic -------------------------------------------------------------------------
    def ask(self, proposal: Proposal) -> Answer:
        self.start()
        s = self.session
        view = self.view(proposal)
        with s.lock:
            s.id += 1
            s.status, s.view, s.units, s.confirm = "proposal", view, len(proposal.units), view.get("confirm")
            s.draft, s.clock, s.answer = [None] * len(proposal.units), None, None
            s.header = f"participant {self.options.participant}" if self.options.participant else "your critique"
            s.answered.clear()
        self.console.print(
            f"proposal {proposal.query} of problem {proposal.problem.planning.seed} is on the page: "
            "waiting for your answer there"
        )
        deadline = None if self.options.timeout_s is None else time.monotonic() + self.options.timeout_s
        while not s.answered.wait(0.25):
            if deadline is not None and time.monotonic() > deadline:
                with s.lock:
                    s.status = "waiting"
                raise CriticTimeout(f"no answer on {self.url} within {self.options.timeout_s:g} s")
        with s.lock:
            answer, clock = s.answer, s.started_clock()
        assert answer is not None  # (answered)
        return Answer(
            answer["accepted"],
            np.asarray(answer["labels"], dtype=bool),
            clock.response(self.interface, self.options.participant, proposal.truth_good),
        )

    def tell(self, text: str) -> None:
        with self.session.lock:
            self.session.told = text
        self.console.print(text, style="cyan")

    def view(self, proposal: Proposal) -> dict:
        from blind_cli.viz.html import view_data

        return view_data(
            proposal.problem,
            proposal.trajectory,
            proposal.guidance,
            None,
            title=proposal.title,
            meshes=self.options.meshes,
        ) | page_extra(proposal)


def _has_display() -> bool:
    """Is there a graphical browser to open? (Without a display Python would start a text browser
    such as lynx in the person's terminal.)"""
    return sys.platform in ("darwin", "win32") or bool(os.environ.get("DISPLAY") or os.environ.get("WAYLAND_DISPLAY"))
