"""The paper's retrieval prompt: the system prompt, the library in words, the user command."""

from __future__ import annotations

import json

from typetele.library import ManipulationType, TypeLibrary
from typetele.library.taxonomy import CATEGORY_TITLES

SYSTEM_PROMPT = "\n".join(  # the paper's supplement, word for word, then one line on idle and two-hand types
    [
        "You are a robotic manipulation expert. When given a user goal and an image of tools or ingredients, "
        "your job is to:",
        "(1) Decompose the task into clear manipulation steps.",
        "(2) Assign a suitable grasping type for each hand (left/right) in every step based on the provided "
        "grasp type library.",
        "(3) Format your response in this structured way:",
        "The task is divided into N steps:",
        "Step 1: [describe the subtask]",
        "Step 2: [describe the subtask]",
        "...",
        "The types in each step are:",
        "Step 1:  Left type: [grasp type name]  Right type: [grasp type name]",
        "Step 2:  Left type: [grasp type name]  Right type: [grasp type name]",
        "...",
        'Use "None" for a hand that holds nothing. A bimanual type takes both hands: name it for both.',
    ]
)

JSON_INSTRUCTION = """Answer with one JSON object only, no other text:
{"steps": [{"description": "<subtask>", "left": "<type name or null>", "right": "<type name or null>"}]}"""

PLAN_JSON_SCHEMA: dict = {
    "type": "object",
    "properties": {
        "steps": {
            "type": "array",
            "items": {
                "type": "object",
                "properties": {
                    "description": {"type": "string"},
                    "left": {"type": ["string", "null"]},
                    "right": {"type": ["string", "null"]},
                },
                "required": ["description", "left", "right"],
            },
        }
    },
    "required": ["steps"],
}


def describe_type(kind: ManipulationType) -> str:
    """One type in words: name, category and its six attributes."""
    a = kind.attributes
    lines = [
        f"- {kind.name} ({CATEGORY_TITLES.get(kind.category, kind.category)}): {kind.description}",
        f"  hand posture: {a.hand_posture}",
        f"  object categories: {', '.join(a.object_categories)}",
        f"  contact parts: {', '.join(a.contact_parts)}",
        f"  part geometry: {', '.join(a.part_geometry)}",
        f"  grasp direction: {a.grasp_direction}",
        f"  purpose: {', '.join(a.purpose)}",
    ]
    if kind.bimanual:
        lines.append("  hands: " + ", ".join(f"{side} = {role}" for side, role in kind.hand_roles.items()))
    return "\n".join(lines)


def library_prompt(library: TypeLibrary) -> str:
    """The grasp type library as text, grouped by category in taxonomy order."""
    parts = ["Grasp type library:"]
    for category, title in CATEGORY_TITLES.items():
        members = library.by_category(category)
        if members:
            parts.append(f"\n{title} types:")
            parts.extend(describe_type(k) for k in members)
    return "\n".join(parts)


def system_prompt(library: TypeLibrary, *, json_output: bool = False) -> str:
    """The paper's system prompt followed by the library (and the JSON instruction if asked)."""
    text = f"{SYSTEM_PROMPT}\n\n{library_prompt(library)}"
    return f"{text}\n\n{JSON_INSTRUCTION}" if json_output else text


def user_prompt(command: str, objects: list[str] | None = None) -> str:
    """``User Command: I want to ...`` with the objects in view, if known."""
    text = command.strip()
    lowered = text.lower()
    if not lowered.startswith(("i want", "i'd like", "i would like")):
        text = f"I want to {text[0].lower()}{text[1:]}" if text else text
    prompt = f"User Command: {text}"
    if objects:
        prompt += f"\nObjects in view: {', '.join(objects)}"
    return prompt


def schema_json() -> str:
    return json.dumps(PLAN_JSON_SCHEMA)
