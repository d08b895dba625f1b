"""The benchmark's results store: one SQLite file per output directory (``results.sqlite``).

Only the parent process writes; workers return plain dicts. Each finished episode goes in with
all its queries in ONE transaction, so an interrupted run never leaves half an episode behind and
a re-run skips exactly the episodes already there (key: scenario, seed, method, config hash).
An episode that raised inside its worker is stored as an error row; a re-run retries it.

Our own tables are ``meta``, ``episodes`` and ``queries``. Alongside them the store keeps OMPL's
Planner Arena tables (``experiments``, ``plannerConfigs``, ``enums``, ``runs``, ``progress``,
the schema of ``ompl_benchmark_statistics.py``), so the file opens in plannerarena.org as is:
one experiment per benchmark configuration (a resumed run adds to it), one planner config per
method, one run per episode (``runs.id`` = ``episodes.id``).
"""

from __future__ import annotations

import json
import platform
import sqlite3
from collections.abc import Iterable
from dataclasses import dataclass
from datetime import datetime, timezone
from pathlib import Path
from typing import Any

from blind_cli.errors import BlindError

SCHEMA_VERSION = 1
APPLICATION = "blind"
DB_NAME = "results.sqlite"

# runs.status (Planner Arena draws an ENUM column as a stacked bar with these descriptions)
STATUS = {0: "accepted", 1: "not accepted within max queries", 2: "crash", 3: "accepted but collides on the true scene"}
# runs.status of a planning benchmark (``blind plan-benchmark``): why a plan failed, first cause first
PLAN_STATUS = {
    0: "solved",
    1: "start invalid",
    2: "goal invalid",
    3: "start or goal within the planner's margin",
    4: "timeout",
    5: "planner failed",
    6: "collides at a waypoint",
    7: "collides between waypoints",
    8: "misses the start or goal",
    9: "crash",
}

SCHEMA = """
CREATE TABLE IF NOT EXISTS meta (key TEXT PRIMARY KEY, value TEXT NOT NULL);
CREATE TABLE IF NOT EXISTS episodes (
    id INTEGER PRIMARY KEY AUTOINCREMENT,
    scenario TEXT NOT NULL,
    seed INTEGER NOT NULL,
    method TEXT NOT NULL,
    config_hash TEXT NOT NULL,
    max_queries INTEGER NOT NULL,
    success INTEGER NOT NULL,
    queries INTEGER NOT NULL,
    total_time REAL, plan_time REAL, learner_time REAL, critic_time REAL,
    guidance_time REAL, connect_time REAL, setup_time REAL,
    error TEXT,
    peak_memory_mb REAL,
    worker TEXT,
    finished_at TEXT,
    accepted INTEGER, unsafe INTEGER, accepted_clearance REAL,
    UNIQUE (scenario, seed, method, config_hash)
);
CREATE TABLE IF NOT EXISTS queries (
    episode_id INTEGER NOT NULL REFERENCES episodes(id) ON DELETE CASCADE,
    query_index INTEGER NOT NULL,
    accepted INTEGER NOT NULL,
    plan_status TEXT,
    valid_on_sensed_map INTEGER,
    labels TEXT,
    timings TEXT,
    violations TEXT,
    guidance TEXT,
    trajectory TEXT,
    PRIMARY KEY (episode_id, query_index)
);
CREATE TABLE IF NOT EXISTS plans (
    id INTEGER PRIMARY KEY AUTOINCREMENT,
    problem_set TEXT NOT NULL,
    problem TEXT NOT NULL,
    planner TEXT NOT NULL,
    config_hash TEXT NOT NULL,
    success INTEGER NOT NULL,
    status INTEGER NOT NULL,
    reason TEXT,
    time REAL, setup_time REAL,
    planner_status TEXT, iterations INTEGER, waypoints INTEGER, path_length REAL,
    start_clearance REAL, goal_clearance REAL, start_map_clearance REAL, goal_map_clearance REAL,
    true_clearance REAL, self_clearance REAL,
    timings TEXT, violations TEXT, trajectory TEXT,
    error TEXT, peak_memory_mb REAL, worker TEXT, finished_at TEXT,
    UNIQUE (problem_set, problem, planner, config_hash)
);
CREATE TABLE IF NOT EXISTS experiments (
    id INTEGER PRIMARY KEY AUTOINCREMENT, name VARCHAR(512),
    totaltime REAL, timelimit REAL, memorylimit REAL, runcount INTEGER,
    version VARCHAR(128), hostname VARCHAR(1024), cpuinfo TEXT,
    date DATETIME, seed VARCHAR(24), setup TEXT,
    max_queries INTEGER, critic TEXT, config_hash TEXT UNIQUE);
CREATE TABLE IF NOT EXISTS plannerConfigs (
    id INTEGER PRIMARY KEY AUTOINCREMENT, name VARCHAR(512) NOT NULL, settings TEXT);
CREATE TABLE IF NOT EXISTS enums (
    name VARCHAR(512), value INTEGER, description TEXT, PRIMARY KEY (name, value));
CREATE TABLE IF NOT EXISTS runs (
    id INTEGER PRIMARY KEY AUTOINCREMENT, experimentid INTEGER, plannerid INTEGER,
    solved BOOLEAN, time REAL, memory REAL, status ENUM, queries INTEGER,
    plan_time REAL, critic_time REAL, learner_time REAL, problem_seed INTEGER,
    FOREIGN KEY (experimentid) REFERENCES experiments(id) ON DELETE CASCADE,
    FOREIGN KEY (plannerid) REFERENCES plannerConfigs(id) ON DELETE CASCADE);
CREATE TABLE IF NOT EXISTS progress (
    runid INTEGER, time REAL, PRIMARY KEY (runid, time),
    FOREIGN KEY (runid) REFERENCES runs(id) ON DELETE CASCADE);
CREATE VIEW IF NOT EXISTS bestPlannerConfigsPerExperiment AS
    SELECT plannerid, experimentid, MIN(avg_solved) AS avg_solved, avg_total_time FROM (
        SELECT plannerid, plannerConfigs.name AS plannerName, experimentid, AVG(solved) AS avg_solved,
               AVG(time) AS avg_total_time
        FROM plannerConfigs INNER JOIN runs ON plannerConfigs.id = runs.plannerid GROUP BY plannerid, experimentid)
    GROUP BY plannerName, experimentid ORDER BY avg_solved DESC, avg_total_time ASC;
CREATE VIEW IF NOT EXISTS bestPlannerConfigs AS
    SELECT plannerid, MIN(avg_solved) AS avg_solved, avg_total_time FROM (
        SELECT plannerid, plannerConfigs.name AS plannerName, AVG(solved) AS avg_solved,
               AVG(time) AS avg_total_time
        FROM plannerConfigs INNER JOIN runs ON plannerConfigs.id = runs.plannerid GROUP BY plannerid)
    GROUP BY plannerName ORDER BY avg_solved DESC, avg_total_time ASC;
"""

PLAN_COLUMNS = (
    "problem_set",
    "problem",
    "planner",
    "config_hash",
    "success",
    "status",
    "reason",
    "time",
    "setup_time",
    "planner_status",
    "iterations",
    "waypoints",
    "path_length",
    "start_clearance",
    "goal_clearance",
    "start_map_clearance",
    "goal_map_clearance",
    "true_clearance",
    "self_clearance",
    "timings",
    "violations",
    "trajectory",
    "error",
    "peak_memory_mb",
    "worker",
    "finished_at",
)
_PLAN_JSON = ("timings", "violations", "trajectory")

EPISODE_COLUMNS = (
    "scenario",
    "seed",
    "method",
    "config_hash",
    "max_queries",
    "success",
    "queries",
    "total_time",
    "plan_time",
    "learner_time",
    "critic_time",
    "guidance_time",
    "connect_time",
    "setup_time",
    "error",
    "peak_memory_mb",
    "worker",
    "finished_at",
    "accepted",
    "unsafe",
    "accepted_clearance",
)
# success = a trajectory accepted AND free on the true scene; unsafe = accepted and colliding (the
# bookkeeping's own check, worker.true_verdict). Columns added after schema 1's first stores: an
# older store gains them on opening (NULL: not checked, such an episode is run again, see finished)
VERDICT_COLUMNS = (("accepted", "INTEGER"), ("unsafe", "INTEGER"), ("accepted_clearance", "REAL"))


@dataclass(frozen=True)
class Experiment:
    """What identifies one benchmark configuration in the Planner Arena tables."""

    name: str
    config_hash: str
    max_queries: int | None  # None: a plan benchmark (no critique loop)
    critic: str
    seed: int
    setup: str  # the scenario, as JSON


def _dumps(value: Any) -> str | None:
    return None if value is None else json.dumps(value, separators=(",", ":"))


class ResultsStore:
    """The SQLite file of one benchmark directory. Only the parent process opens it for writing."""

    def __init__(self, path: Path, conn: sqlite3.Connection):
        self.path = path
        self.conn = conn

    # ---- opening -------------------------------------------------------------------------
    @classmethod
    def create(cls, directory: Path, scenario: str, statuses: dict[int, str] = STATUS) -> ResultsStore:
        """Open ``directory/results.sqlite`` for a run of ``scenario``, creating it when missing.
        ``statuses``: the descriptions of ``runs.status`` (Planner Arena's enum)."""
        directory.mkdir(parents=True, exist_ok=True)
        path = directory / DB_NAME
        fresh = not path.exists() or path.stat().st_size == 0
        conn = _connect(path, wal=fresh)
        if not fresh:
            meta = _read_meta(path, conn)
            conn.execute("PRAGMA journal_mode=WAL")
            if meta.get("scenario") != scenario:
                conn.close()
                raise BlindError(
                    f"{path}: holds results of scenario {meta.get('scenario')!r}, not {scenario!r}; "
                    f"choose another output directory (-o)"
                )
        try:
            with conn:
                conn.executescript(SCHEMA)
                _add_verdict_columns(conn)
                conn.executemany(
                    "INSERT OR IGNORE INTO meta VALUES (?, ?)",
                    [
                        ("application", APPLICATION),
                        ("schema_version", str(SCHEMA_VERSION)),
                        ("scenario", scenario),
                        ("created", _now()),
                    ],
                )
                conn.executemany("INSERT OR REPLACE INTO enums VALUES ('status', ?, ?)", list(statuses.items()))
        except sqlite3.DatabaseError as exc:
            conn.close()
            raise BlindError(f"{path}: cannot write the results database: {exc}") from None
        return cls(path, conn)

    @classmethod
    def open(cls, directory: Path) -> ResultsStore:
        """Open an existing store for reading; anything else there is a one-line :class:`BlindError`."""
        path = Path(directory)
        if not path.exists():
            raise BlindError(f"{directory}: no such directory")
        if path.is_dir():
            path = path / DB_NAME
        if not path.exists():
            raise BlindError(f"{path.parent}: no {DB_NAME} (run `blind benchmark -o {path.parent}` first)")
        if path.stat().st_size == 0:
            raise BlindError(f"{path}: empty file, not a blind results database")
        conn = _connect(path, wal=False)
        _read_meta(path, conn)
        if not {c for c, _ in VERDICT_COLUMNS} <= _columns(conn, "episodes"):
            try:
                with conn:
                    _add_verdict_columns(conn)
            except sqlite3.DatabaseError as exc:  # a read-only copy of an older store
                conn.close()
                raise BlindError(
                    f"{path}: an older results store without the true-scene verdicts, and it cannot "
                    f"be upgraded here ({exc}); open a writable copy"
                ) from None
        return cls(path, conn)

    def close(self) -> None:
        self.conn.close()

    def __enter__(self) -> ResultsStore:
        return self

    def __exit__(self, *exc) -> None:
        self.close()

    # ---- meta ----------------------------------------------------------------------------
    def meta(self) -> dict[str, str]:
        return dict(self.conn.execute("SELECT key, value FROM meta"))

    def set_meta(self, key: str, value: Any) -> None:
        with self.conn:
            self.conn.execute("INSERT OR REPLACE INTO meta VALUES (?, ?)", (key, json.dumps(value)))

    def get_meta(self, key: str, default: Any = None) -> Any:
        row = self.conn.execute("SELECT value FROM meta WHERE key = ?", (key,)).fetchone()
        return default if row is None else json.loads(row[0])

    # ---- Planner Arena bookkeeping ---------------------------------------------------------
    def experiment_id(self, exp: Experiment) -> int:
        """The Planner Arena experiment of a configuration (created on first use, reused on resume)."""
        row = self.conn.execute("SELECT id FROM experiments WHERE config_hash = ?", (exp.config_hash,)).fetchone()
        if row is not None:
            return int(row[0])
        from blind_cli import __version__

        with self.conn:
            cur = self.conn.execute(
                "INSERT INTO experiments (name, totaltime, timelimit, memorylimit, runcount, version, hostname, "
                "cpuinfo, date, seed, setup, max_queries, critic, config_hash) VALUES (?,?,?,?,?,?,?,?,?,?,?,?,?,?)",
                (
                    exp.name,
                    0.0,
                    None,
                    None,
                    0,
                    f"blind {__version__}",
                    platform.node(),
                    _cpuinfo(),
                    _now(),
                    str(exp.seed),
                    exp.setup,
                    exp.max_queries,
                    exp.critic,
                    exp.config_hash,
                ),
            )
        return inserted(cur)

    def planner_id(self, method: str, settings: dict) -> int:
        text = json.dumps(settings, sort_keys=True)
        row = self.conn.execute(
            "SELECT id FROM plannerConfigs WHERE name = ? AND settings = ?", (method, text)
        ).fetchone()
        if row is not None:
            return int(row[0])
        with self.conn:
            cur = self.conn.execute("INSERT INTO plannerConfigs (name, settings) VALUES (?, ?)", (method, text))
        return inserted(cur)

    # ---- episodes ------------------------------------------------------------------------
    def finished(self, scenario: str) -> set[tuple[int, str, str]]:
        """(seed, method, config hash) of every episode that finished without an error and with
        the true-scene verdict (an older store's episodes without it are run again)."""
        rows = self.conn.execute(
            "SELECT seed, method, config_hash FROM episodes WHERE scenario = ? AND error IS NULL "
            "AND accepted IS NOT NULL",
            (scenario,),
        )
        return {(int(s), m, h) for s, m, h in rows}

    def backfill_oracle_verdicts(self, config_hashes: list[str]) -> int:
        """Episodes of an older store judged by the oracle itself, under ``config_hashes``, get their
        verdict without a re-run: the oracle accepts only what its own check calls free, so
        accepted = success and unsafe = 0. Returns how many rows were filled."""
        if not config_hashes:
            return 0
        marks = ", ".join("?" * len(config_hashes))
        with self.conn:
            cur = self.conn.execute(
                f"UPDATE episodes SET accepted = success, unsafe = 0 WHERE accepted IS NULL AND error IS NULL "
                f"AND config_hash IN ({marks})",
                tuple(config_hashes),
            )
        return cur.rowcount

    def insert(self, row: dict[str, Any], experiment_id: int | None = None, planner_id: int | None = None) -> int:
        """Store one episode (a worker's result dict) with its queries, in one transaction.

        An earlier row under the same key (an error row being retried) is replaced.
        """
        values = {k: row.get(k) for k in EPISODE_COLUMNS}
        values["success"] = int(bool(values["success"]))
        for k in ("accepted", "unsafe"):
            values[k] = None if values[k] is None else int(bool(values[k]))
        values["finished_at"] = values["finished_at"] or _now()
        key = (values["scenario"], values["seed"], values["method"], values["config_hash"])
        with self.conn:
            old = self.conn.execute(
                "SELECT id FROM episodes WHERE scenario = ? AND seed = ? AND method = ? AND config_hash = ?", key
            ).fetchone()
            if old is not None:
                self.conn.execute("DELETE FROM runs WHERE id = ?", (old[0],))
                self.conn.execute("DELETE FROM episodes WHERE id = ?", (old[0],))  # queries cascade
            cur = self.conn.execute(
                f"INSERT INTO episodes ({', '.join(EPISODE_COLUMNS)}) VALUES ({', '.join('?' * len(EPISODE_COLUMNS))})",
                [values[k] for k in EPISODE_COLUMNS],
            )
            episode_id = inserted(cur)
            self.conn.executemany(
                "INSERT INTO queries (episode_id, query_index, accepted, plan_status, valid_on_sensed_map, labels, "
                "timings, violations, guidance, trajectory) VALUES (?,?,?,?,?,?,?,?,?,?)",
                [
                    (
                        episode_id,
                        int(q["index"]),
                        int(bool(q["accepted"])),
                        q.get("plan_status"),
                        None if q.get("valid_on_sensed_map") is None else int(bool(q["valid_on_sensed_map"])),
                        _dumps(q.get("labels")),
                        _dumps(
                            {**(q.get("timings") or {}), "reviews": q.get("reviews", 1)}
                        ),  # a count beside the times
                        _dumps(q.get("violations")),
                        _dumps(q.get("guidance")),
                        _dumps(q.get("waypoints")),
                    )
                    for q in row.get("query_rows", ())
                ],
            )
            if experiment_id is not None and planner_id is not None:
                status = 2 if values["error"] is not None else 0 if values["success"] else 3 if values["unsafe"] else 1
                self.conn.execute(
                    "INSERT INTO runs (id, experimentid, plannerid, solved, time, memory, status, queries, plan_time, "
                    "critic_time, learner_time, problem_seed) VALUES (?,?,?,?,?,?,?,?,?,?,?,?)",
                    (
                        episode_id,
                        experiment_id,
                        planner_id,
                        values["success"],
                        values["total_time"],
                        values["peak_memory_mb"],
                        status,
                        values["queries"],
                        values["plan_time"],
                        values["critic_time"],
                        values["learner_time"],
                        values["seed"],
                    ),
                )
                self._count_runs(experiment_id)
        return episode_id

    def _count_runs(self, experiment_id: int) -> None:
        """An experiment's run count and total time, from its runs (inside the caller's transaction)."""
        self.conn.execute(
            "UPDATE experiments SET runcount = (SELECT COUNT(*) FROM runs WHERE experimentid = ?), "
            "totaltime = (SELECT COALESCE(SUM(time), 0) FROM runs WHERE experimentid = ?) WHERE id = ?",
            (experiment_id, experiment_id, experiment_id),
        )

    # ---- plans (``blind plan-benchmark``) ----------------------------------------------------
    def finished_plans(self) -> set[tuple[str, str, str, str]]:
        """(problem set, problem, planner, config hash) of every plan that ran without a crash."""
        rows = self.conn.execute("SELECT problem_set, problem, planner, config_hash FROM plans WHERE error IS NULL")
        return {tuple(r) for r in rows}

    def insert_plan(self, row: dict[str, Any], experiment_id: int, planner_id: int) -> int:
        """Store one plan (a worker's result dict) and its Planner Arena run, in one transaction;
        an earlier row under the same key (a crash being retried) is replaced."""
        values = {k: row.get(k) for k in PLAN_COLUMNS}
        values["success"] = int(bool(values["success"]))
        values["finished_at"] = values["finished_at"] or _now()
        for k in _PLAN_JSON:
            values[k] = _dumps(values[k])
        key = (values["problem_set"], values["problem"], values["planner"], values["config_hash"])
        with self.conn:
            old = self.conn.execute(
                "SELECT id FROM plans WHERE problem_set = ? AND problem = ? AND planner = ? AND config_hash = ?", key
            ).fetchone()
            if old is not None:
                self.conn.execute("DELETE FROM runs WHERE id = ?", (old[0],))
                self.conn.execute("DELETE FROM plans WHERE id = ?", (old[0],))
            cur = self.conn.execute(
                f"INSERT INTO plans ({', '.join(PLAN_COLUMNS)}) VALUES ({', '.join('?' * len(PLAN_COLUMNS))})",
                [values[k] for k in PLAN_COLUMNS],
            )
            plan_id = inserted(cur)
            self.conn.execute(
                "INSERT INTO runs (id, experimentid, plannerid, solved, time, memory, status, plan_time) "
                "VALUES (?,?,?,?,?,?,?,?)",
                (
                    plan_id,
                    experiment_id,
                    planner_id,
                    values["success"],
                    values["time"],
                    values["peak_memory_mb"],
                    values["status"],
                    values["time"],
                ),
            )
            self._count_runs(experiment_id)
        return plan_id

    def plans(self, where: str = "", params: Iterable = ()) -> list[dict[str, Any]]:
        """Plan rows as dicts, JSON columns decoded, in insertion order."""
        sql = f"SELECT id, {', '.join(PLAN_COLUMNS)} FROM plans" + (f" WHERE {where}" if where else "")
        cur = self.conn.execute(sql + " ORDER BY id", tuple(params))
        names = [d[0] for d in cur.description]
        out = []
        for r in cur:
            row = dict(zip(names, r))
            for k in _PLAN_JSON:
                row[k] = None if row[k] is None else json.loads(row[k])
            out.append(row)
        return out

    def episodes(self, where: str = "", params: Iterable = ()) -> list[dict[str, Any]]:
        """Episode rows as dicts (``where``: an SQL condition on ``episodes``), in insertion order."""
        sql = f"SELECT id, {', '.join(EPISODE_COLUMNS)} FROM episodes"
        if where:
            sql += f" WHERE {where}"
        cur = self.conn.execute(sql + " ORDER BY id", tuple(params))
        names = [d[0] for d in cur.description]
        return [dict(zip(names, r)) for r in cur]

    def queries(self, episode_ids: Iterable[int] | None = None) -> list[dict[str, Any]]:
        """Query rows, JSON columns decoded."""
        sql = "SELECT * FROM queries"
        params: tuple = ()
        if episode_ids is not None:
            ids = list(episode_ids)
            sql += f" WHERE episode_id IN ({', '.join('?' * len(ids))})"
            params = tuple(ids)
        cur = self.conn.execute(sql + " ORDER BY episode_id, query_index", params)
        names = [d[0] for d in cur.description]
        out = []
        for r in cur:
            q = dict(zip(names, r))
            for k in ("labels", "timings", "violations", "guidance", "trajectory"):
                q[k] = None if q[k] is None else json.loads(q[k])
            out.append(q)
        return out


def _columns(conn: sqlite3.Connection, table: str) -> set[str]:
    return {row[1] for row in conn.execute(f"PRAGMA table_info({table})")}


def _add_verdict_columns(conn: sqlite3.Connection) -> None:
    """The true-scene verdict columns, added to an older store's ``episodes`` (inside a transaction)."""
    have = _columns(conn, "episodes")
    for name, kind in VERDICT_COLUMNS:
        if name not in have:
            conn.execute(f"ALTER TABLE episodes ADD COLUMN {name} {kind}")


def _connect(path: Path, wal: bool) -> sqlite3.Connection:
    """A connection; WAL only once the file is known to be ours (a foreign file is left as it was)."""
    try:
        conn = sqlite3.connect(path, timeout=30)
        if wal:
            conn.execute("PRAGMA journal_mode=WAL")
        conn.execute("PRAGMA foreign_keys=ON")
    except sqlite3.DatabaseError as exc:
        raise BlindError(f"{path}: not a blind results database ({exc})") from None
    return conn


def _read_meta(path: Path, conn: sqlite3.Connection) -> dict[str, str]:
    """The ``meta`` table, checked to be ours and of a schema version we read."""
    try:
        meta = dict(conn.execute("SELECT key, value FROM meta"))
    except sqlite3.DatabaseError as exc:
        conn.close()
        what = "corrupt or not an SQLite file" if "not a database" in str(exc) or "malformed" in str(exc) else str(exc)
        raise BlindError(f"{path}: not a blind results database ({what})") from None
    if meta.get("application") != APPLICATION:
        conn.close()
        raise BlindError(f"{path}: not a blind results database (no blind meta table)")
    if meta.get("schema_version") != str(SCHEMA_VERSION):
        conn.close()
        raise BlindError(
            f"{path}: results schema version {meta.get('schema_version')}, this blind reads {SCHEMA_VERSION}"
        )
    return meta


def inserted(cur: sqlite3.Cursor) -> int:
    """The id of the row an INSERT just wrote."""
    assert cur.lastrowid is not None, "not after an INSERT"
    return cur.lastrowid


def _now() -> str:
    return datetime.now(timezone.utc).isoformat(timespec="seconds")


def _cpuinfo() -> str:
    try:
        for line in Path("/proc/cpuinfo").read_text().splitlines():
            if line.startswith("model name"):
                return line.split(":", 1)[1].strip()
    except OSError:
        pass
    return platform.processor()
