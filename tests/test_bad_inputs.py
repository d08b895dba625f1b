"""Bad input through the real entry point (issue 16's list, and more tried since; docs/hardening.md
is the table): exactly one line on stderr saying which file or option and what was expected, exit
code 2, no traceback, nothing done first."""

import copy

import pytest
import yaml

from blind_cli.scenario import resolve_scenario
from test_cli_options import blind  # the real entry point, in process

BASE = yaml.safe_load(resolve_scenario("fetch_box").read_text())


def scenario(tmp_path, name: str, change) -> str:
    doc = copy.deepcopy(BASE)
    change(doc)
    path = tmp_path / f"{name}.yaml"
    path.write_text(yaml.safe_dump(doc))
    return str(path)


def bomb(levels: int = 9) -> str:
    """A billion laughs: ``levels`` anchors of ten aliases each (10**9 leaves if expanded) as the
    scene's objects."""
    text = 'l0: &l0 ["lol", "lol", "lol", "lol", "lol", "lol", "lol", "lol", "lol", "lol"]\n'
    for i in range(1, levels):
        text += f"l{i}: &l{i} [" + ", ".join([f"*l{i - 1}"] * 10) + "]\n"
    return (
        yaml.safe_dump({k: v for k, v in BASE.items() if k != "scene"}) + text + f"scene: {{objects: *l{levels - 1}}}\n"
    )


CASES = {  # name: (files to write {name: text or bytes}, args with {tmp}, expected text of the one line)
    "a directory": ({}, ["validate", "{tmp}"], "{tmp}: is a directory, expected a YAML file"),
    "not UTF-8": (
        {"s.yaml": b"\xff\xfe\x00name: x\x81"},
        ["validate", "{tmp}/s.yaml"],
        "{tmp}/s.yaml: cannot read: 'utf-8' codec can't decode byte 0xff in position 0",
    ),
    "unknown scenario name": (
        {},
        ["solve", "fetch_bx"],
        "error: fetch_bx: no such file and no bundled scenario of that name (bundled: fetch_box",
    ),
    "unknown method": ({}, ["solve", "-m", "nope", "-o", "{tmp}/out"], "error: no method named 'nope'; available: "),
    "corrupt roadmap": (
        {"g.npz": b"PK\x03\x04garbage"},
        ["plan", "--roadmap", "{tmp}/g.npz", "-o", "{tmp}/out"],
        "error: {tmp}/g.npz: corrupt or truncated roadmap file (BadZipFile: File is not a zip file)",
    ),
    "missing roadmap": (
        {},
        ["plan", "--roadmap", "{tmp}/none.npz", "-o", "{tmp}/out"],
        "error: {tmp}/none.npz: file not found, expected a roadmap .npz",
    ),
    "compare without results": (
        {},
        ["compare", "{tmp}", "--methods", "blind,p-blind"],
        "error: {tmp}: no results.sqlite (run `blind benchmark -o {tmp}` first)",
    ),
    "import-scene of a missing file": (
        {},
        ["import-scene", "{tmp}/none.yaml", "-o", "{tmp}/x.yaml"],
        "error: {tmp}/none.yaml: file not found",
    ),
}


@pytest.mark.parametrize("case", list(CASES))
def test_bad_input_is_one_line_and_exit_2(monkeypatch, capsys, tmp_path, case):
    files, args, expected = CASES[case]
    for name, content in files.items():
        (tmp_path / name).write_bytes(content if isinstance(content, bytes) else content.encode())
    code, _, err = blind(monkeypatch, capsys, *(a.format(tmp=tmp_path) for a in args))
    lines = err.strip().splitlines()
    assert code == 2 and len(lines) == 1 and lines[0].startswith(expected.format(tmp=tmp_path)), err


@pytest.mark.parametrize(
    "change, field, says",
    [
        (lambda d: d["sensor"].update(width="wide"), "sensor.width", "Input should be a valid integer"),
        (lambda d: d.update(planner={"name": "nope"}), "planner.name", "no planner named 'nope'; available: "),
        (lambda d: d["sensor"].update(widht=10), "sensor.widht", "unknown key"),
    ],
)
def test_a_wrong_setting_is_one_line_naming_file_and_field(monkeypatch, capsys, tmp_path, change, field, says):
    path = scenario(tmp_path, "s", change)
    code, _, err = blind(monkeypatch, capsys, "validate", path)
    assert code == 2 and err.strip().startswith(f"{path}: {field}: {says}") and len(err.strip().splitlines()) == 1, err


def test_a_yaml_bomb_is_never_expanded(monkeypatch, capsys, tmp_path):
    """10**9 leaves if expanded: PyYAML shares the aliased lists, and the schema rejects the first
    level (a list where an object goes): one line per object of the first level (10), and one per
    unknown top-level key holding an anchor (9)."""
    (tmp_path / "bomb.yaml").write_text(bomb())
    code, _, err = blind(monkeypatch, capsys, "validate", str(tmp_path / "bomb.yaml"))
    lines = err.strip().splitlines()
    assert code == 2 and len(lines) == 19, err
    assert sum(": scene.objects[" in line and "valid dictionary" in line for line in lines) == 10
    assert all(line.startswith(f"{tmp_path / 'bomb.yaml'}: ") for line in lines)


def test_a_urdf_element_without_its_name_is_one_line(tmp_path):
    """A URDF joint without name= used to flow on as None (into the planned joints, the end effector)."""
    from blind_cli.description import RobotDescription, resolve
    from blind_cli.errors import BlindError

    (tmp_path / "r.urdf").write_text(
        "<robot name='r'><link name='a'/><link name='b'/><joint type='revolute'>"
        "<parent link='a'/><child link='b'/></joint></robot>"
    )
    with pytest.raises(BlindError, match=r"^robot: <joint> has no name=\.\.\. attribute$"):
        resolve(RobotDescription(urdf=str(tmp_path / "r.urdf"), planning_joints=("j",)))
