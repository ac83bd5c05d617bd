"""One name per thing: no class in the packages' sources shares its name with a message type
(docs/architecture.md, "Layout"; a core type and a message type of one name were easy to
mix up in the converters)."""
import ast
from pathlib import Path

_SRC = Path(__file__).resolve().parents[2] / "src"


def _message_names() -> set[str]:
    """The stems of every scalf_msgs .msg file."""
    return {p.stem for p in (_SRC / "scalf_msgs" / "msg").glob("*.msg")}


def _classes() -> list[tuple[str, str]]:
    """(file, class name) of every class defined in the packages' Python sources."""
    out = []
    for path in sorted(_SRC.glob("*/*/**/*.py")):
        tree = ast.parse(path.read_text(), filename=str(path))
        out += [(str(path.relative_to(_SRC)), node.name) for node in ast.walk(tree)
                if isinstance(node, ast.ClassDef)]
    return out


def test_the_sources_and_messages_are_found() -> None:
    names, classes = _message_names(), _classes()
    assert {"GaitState", "LegTargets", "TorsoState", "GaitRequest"} <= names
    assert ("scalf_gait_fsm/scalf_gait_fsm/gait_types.py", "GaitFsmOutput") in classes


def test_no_class_shares_its_name_with_a_message() -> None:
    names = _message_names()
    clashes = [f"{f}: class {c}" for f, c in _classes() if c in names]
    assert not clashes, "a class named like a scalf_msgs message: " + "; ".join(clashes)
