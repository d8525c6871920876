"""Every data member of every serialised C++ class is in its archive save and in its load.

A class is serialised when its header (under ``cpp/include/motslam``) declares
``save(ArchiveWriter&``; its data members (private ones ending in ``_`` and public fields alike,
nested structs as classes of their own) are read from that header, and each must appear as a
name in the bodies of its ``Class::save*`` and of its ``Class::load*`` definitions (under
``cpp/src``); a static load, which builds its object, may instead pass the member's value to a
constructor through a local named after it without the ``_``. Members kept out on purpose are
listed in ``NOT_SAVED`` with the reason.
PinholeCamera and OrbConfig, which sit below the archive, are checked against the functions of
the frame's archive that encode them. (Config has its own table test; cv::KeyPoint and SE3 are
encoded whole by the archive and its round-trip tests check them.)

It reads the sources, so it holds on every compiler and platform, unlike the ``sizeof``
tripwire it replaces; the last tests add a member to a real header, or drop one from a real
save, and check that it is caught.
"""

from __future__ import annotations

import re
from dataclasses import dataclass, field
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[2]
INCLUDE = ROOT / "cpp" / "include" / "motslam"
SOURCES = ROOT / "cpp" / "src"

#: (class, member) -> why it is not in the file.
NOT_SAVED: dict[tuple[str, str], str] = {
    ("Frame", "grid_"): "rebuilt from the keypoints by load_features; copies share the features",
    ("Map", "keyframe_index_"): "rebuilt from keyframes_ by load (index_keyframes)",
    ("Tracker", "config_"): "settings: the System is rebuilt from the file's Config",
    ("Tracker", "map_"): "a reference to the System's Map, which saves itself",
    ("Tracker", "optimizer_"): "no state: made from the Config",
    ("Tracker", "relocalizer_"): "no state: made from the Config",
    ("LocalMapper", "config_"): "settings: the System is rebuilt from the file's Config",
    ("LocalMapper", "map_"): "a reference to the System's Map, which saves itself",
    ("LocalMapper", "objects_"): "a pointer to the System's ObjectMap, which saves itself",
    ("ObjectTracker", "config_"): "settings: the System is rebuilt from the file's Config",
    ("ObjectTracker", "objects_"): "a reference to the System's ObjectMap, which saves itself",
    ("ObjectTracker", "optimizer_"): "no state: made from the Config",
    ("SortTracker", "config_"): "settings: Config.sort",
    ("SortTracker", "high_score_"): "settings: from Config.sort_low_score",
    ("World3dTracker", "options_"): "settings: made from the Config (world3d_options)",
    ("StaticObjectClassifier", "options_"): "settings: made from the Config",
    ("StandingObjectFusion", "options_"): "settings: made from the Config",
    ("System", "config_"): "the file's config section (io/config_codec), read before the rest",
    ("System", "extractor_"): "no state: made from the Config",
    ("System", "mutex_"): "a lock, not state",
    ("System", "map_mutex_"): "a lock, not state",
    (
        "System",
        "mapping_",
    ): "the mapping thread: idle when saved (hold_steps), made from the Config",
    ("LocalMappingStats", "aborted_bas"): "thread mode's outcome of the last keyframe, not state",
    ("LocalMappingStats", "skipped_bas"): "thread mode's outcome of the last keyframe, not state",
    ("LocalMappingStats", "discarded"): "thread mode's outcome of the last keyframe, not state",
    ("LocalMappingStats", "seconds"): "a wall time, as ba_seconds but kept out of the format",
}

#: The serialised classes (a class that gains save / load joins this list).
SERIALISED = {
    "Box3dKalmanFilter",
    "BoxKalmanFilter",
    "Detections",
    "Frame",
    "KeyFrame",
    "LocalMapper",
    "LocalMappingStats",
    "Map",
    "MapPoint",
    "ObjectFrameResult",
    "ObjectMap",
    "ObjectPoint",
    "ObjectState",
    "ObjectTracker",
    "SortTracker",
    "SortTracker::Entry",
    "StandingObjectFusion",
    "StandingObjectFusion::Sample",
    "StaticObjectClassifier",
    "StaticObjectClassifier::Sample",
    "System",
    "System::FrameRecord",
    "Track",
    "Tracker",
    "World3dTracker",
    "World3dTracker::Entry",
}

#: Value types below the archive: class -> (header, the functions that save and load it).
ENCODED_BY = {
    "PinholeCamera": ("geometry/camera.h", "save_camera", "load_camera"),
    "OrbConfig": ("features/orb_extractor.h", "save_orb", "load_orb"),
}


@dataclass
class CppClass:
    name: str  # qualified: "SortTracker::Entry"
    members: list[str] = field(default_factory=list)
    serialised: bool = False
    static_load: bool = False


def strip_comments_and_strings(text: str) -> str:
    """C++ text without comments, and with string and character literals emptied."""
    pattern = re.compile(
        r'//[^\n]*|/\*.*?\*/|"(?:\\.|[^"\\\n])*"|\'(?:\\.|[^\'\\\n])+\'', re.DOTALL
    )

    def replace(m: re.Match[str]) -> str:
        s = m.group(0)
        if s.startswith("/"):
            return "\n" * s.count("\n") if s.startswith("/*") else ""
        return '""' if s.startswith('"') else "' '"

    return pattern.sub(replace, text)


def matching(text: str, start: int, open_: str, close: str) -> int:
    """Index just past the bracket closing the one at ``start``."""
    depth = 0
    for i in range(start, len(text)):
        if text[i] == open_:
            depth += 1
        elif text[i] == close:
            depth -= 1
            if depth == 0:
                return i + 1
    raise ValueError(f"unbalanced {open_!r} at {start}")


def split_top_level(text: str, sep: str) -> list[str]:
    """``text`` split at ``sep`` outside (), <>, [] and {}."""
    parts, depth, current = [], 0, ""
    for c in text:
        if c in "(<[{":
            depth += 1
        elif c in ")>]}":
            depth -= 1
        if c == sep and depth == 0:
            parts.append(current)
            current = ""
        else:
            current += c
    parts.append(current)
    return parts


CLASS_HEAD = re.compile(r"\b(?<!enum\s)(class|struct)\s+(\w+)\s*(?:final\s*)?(?::[^{;()]*)?\{")
SAVE = re.compile(r"\bsave\s*\([^)]*\bArchiveWriter\s*&")
STATIC_LOAD = re.compile(r"\bstatic\b[^;]*\bload\w*\s*\(")
SKIPPED = re.compile(r"^(friend|using|typedef|static|template|enum|class|struct|union)\b")


def member_names(statement: str) -> list[str]:
    """The data members a class-body statement declares (none for a function or a type)."""
    s = re.sub(r"\b(public|private|protected)\s*:(?!:)", " ", statement)
    s = re.sub(r"\[\[.*?\]\]", " ", s).strip()
    if not s or SKIPPED.match(s) or "operator" in s:
        return []
    declarators = split_top_level(s, ",")
    if "(" in split_top_level(declarators[0], "=")[0].replace("{}", ""):
        # A function (declared, or defined with a body), or a constructor.
        angle_free = re.sub(r"<[^<>]*>", "", split_top_level(declarators[0], "=")[0])
        if "(" in angle_free:
            return []
    names = []
    for d in declarators:
        d = split_top_level(d, "=")[0]
        d = re.sub(r"\{\}|\[[^\]]*\]", "", d)
        idents = re.findall(r"[A-Za-z_]\w*", d)
        if idents:
            names.append(idents[-1])
    return names


def add_statement(cls: CppClass, statement: str) -> None:
    cls.members.extend(member_names(statement))
    cls.serialised |= bool(SAVE.search(statement))
    cls.static_load |= bool(STATIC_LOAD.search(statement))


def parse_classes(text: str, outer: str = "") -> list[CppClass]:
    """Every class and struct defined in ``text`` (nested ones with qualified names)."""
    text = strip_comments_and_strings(text)
    found: list[CppClass] = []
    pos = 0
    while m := CLASS_HEAD.search(text, pos):
        open_at = m.end() - 1
        end = matching(text, open_at, "{", "}")
        name = f"{outer}::{m.group(2)}" if outer else m.group(2)
        cls = CppClass(name)
        body = text[open_at + 1 : end - 1]
        found.append(cls)
        statement, i = "", 0
        while i < len(body):
            c = body[i]
            if c == "{":
                close = matching(body, i, "{", "}")
                if re.search(r"\b(class|struct|union|enum)\b[^;()]*$", statement):
                    found.extend(parse_classes(statement + body[i:close], name))
                    statement, i = "", body.index(";", close) + 1 if ";" in body[close:] else close
                    continue
                statement += "{}"
                i = close
                if "(" in re.sub(r"<[^<>]*>", "", statement):
                    add_statement(cls, statement)
                    statement = ""
                continue
            if c == ";":
                add_statement(cls, statement)
                statement = ""
            else:
                statement += c
            i += 1
        pos = end
    return found


DEFINITION = re.compile(
    r"^(?P<head>[A-Za-z_][^;{}\n]*?)\b(?P<name>[A-Za-z_]\w*(?:::\w+)*)\s*\(", re.M
)


def definitions(text: str) -> dict[str, str]:
    """Function name (qualified as written) -> body, for the definitions at the file's top."""
    text = strip_comments_and_strings(text)
    out: dict[str, str] = {}
    for m in DEFINITION.finditer(text):
        after = matching(text, m.end() - 1, "(", ")")
        brace = text.find("{", after)
        semicolon = text.find(";", after)
        if brace < 0 or (0 <= semicolon < brace):
            continue
        out[m.group("name")] = (
            out.get(m.group("name"), "") + text[brace : matching(text, brace, "{", "}")]
        )
    return out


def names_in(body: str) -> set[str]:
    return set(re.findall(r"[A-Za-z_]\w*", body))


def missing_members(headers: dict[str, str], sources: dict[str, str]) -> list[str]:
    """What is not saved or not loaded, one line each (empty when every member is)."""
    classes = {c.name: c for text in headers.values() for c in parse_classes(text)}
    bodies: dict[str, str] = {}
    for text in sources.values():
        for name, body in definitions(text).items():
            bodies[name] = bodies.get(name, "") + body
    problems = []
    serialised = sorted(n for n, c in classes.items() if c.serialised)
    if set(serialised) != SERIALISED:
        problems.append(f"serialised classes found {serialised}, expected {sorted(SERIALISED)}")
    for (cls, member), _ in NOT_SAVED.items():
        if cls not in classes or member not in classes[cls].members:
            problems.append(f"NOT_SAVED lists {cls}::{member}, which is not a member")
    for name in serialised:
        sides = {
            side: " ".join(b for f, b in bodies.items() if re.fullmatch(rf"{name}::{side}\w*", f))
            for side in ("save", "load")
        }
        for side, body in sides.items():
            if not body:
                problems.append(f"{name}: no {side} definition under cpp/src")
                continue
            present = names_in(body)
            by_local = side == "load" and classes[name].static_load
            for member in classes[name].members:
                found = member in present or (by_local and member.rstrip("_") in present)
                if (name, member) not in NOT_SAVED and not found:
                    problems.append(f"{name}::{member} is not in {name}::{side}")
    for name, (_, save, load) in ENCODED_BY.items():
        for function in (save, load):
            present = names_in(bodies.get(function, ""))
            for member in classes[name].members:
                if member.rstrip("_") not in present:
                    problems.append(f"{name}::{member} is not in {function}")
    return problems


def read_tree() -> tuple[dict[str, str], dict[str, str]]:
    headers = {str(p.relative_to(INCLUDE)): p.read_text() for p in INCLUDE.rglob("*.h")}
    sources = {str(p.relative_to(SOURCES)): p.read_text() for p in SOURCES.rglob("*.cc")}
    return headers, sources


def test_every_member_of_every_serialised_class_is_saved_and_loaded() -> None:
    headers, sources = read_tree()
    assert missing_members(headers, sources) == []


def test_the_parser_reads_the_members_it_should() -> None:
    """A check of the checker on members of several shapes (so it cannot pass vacuously)."""
    headers, _ = read_tree()
    classes = {c.name: c for text in headers.values() for c in parse_classes(text)}
    assert classes["MapPoint"].members == [
        "last_local_map_frame",
        "last_seen_frame",
        "id_",
        "p_w_",
        "descriptor_",
        "observations_",
        "normal_",
        "min_distance_",
        "max_distance_",
        "visible_",
        "found_",
        "bad_",
        "first_keyframe_id_",
        "first_frame_id_",
        "reference_keyframe_id_",
        "from_depth_",
    ]
    assert classes["SortTracker::Entry"].members == ["track", "filter", "was_confirmed"]
    assert "velocity" in classes["ObjectState"].members
    assert "linear_velocity_w" not in classes["ObjectState"].members
    assert classes["PinholeCamera"].members == ["fx_", "fy_", "cx_", "cy_", "width_", "height_"]
    assert classes["System"].members[-2:] == ["mutex_", "mapping_"]


@pytest.mark.parametrize(
    ("header", "after", "member", "name"),
    [
        (
            "slam/tracker.h",
            "  int last_inliers_ = 0;",
            "  int frames_since_keyframe_ = 0;",
            "Tracker::frames_since_keyframe_",
        ),
        (
            "map/object_map.h",
            "  bool bad = false;\n",
            "  double weight = 1.0;\n",
            "ObjectPoint::weight",
        ),
        (
            "objects/sort_tracker.h",
            "    bool was_confirmed;",
            "    int misses = 0;",
            "SortTracker::Entry::misses",
        ),
        (
            "system.h",
            "  long next_frame_id_ = 0;",
            "  std::vector<double> step_seconds_;",
            "System::step_seconds_",
        ),
    ],
)
def test_a_member_added_to_a_header_and_forgotten_is_caught(
    header: str, after: str, member: str, name: str
) -> None:
    headers, sources = read_tree()
    assert after in headers[header]
    headers[header] = headers[header].replace(after, after + "\n" + member, 1)
    problems = missing_members(headers, sources)
    cls = name.rsplit("::", 1)[0]
    assert problems == [f"{name} is not in {cls}::save", f"{name} is not in {cls}::load"]


def test_a_member_dropped_from_a_save_is_caught() -> None:
    headers, sources = read_tree()
    source = "slam/tracker_archive.cc"
    assert "  w.i32(lost_frames_);\n" in sources[source]
    sources[source] = sources[source].replace("  w.i32(lost_frames_);\n", "")
    assert missing_members(headers, sources) == ["Tracker::lost_frames_ is not in Tracker::save"]
