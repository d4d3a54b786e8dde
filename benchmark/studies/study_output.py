"""How a study script hands over its result: a JSON file, or standard output."""

from __future__ import annotations

import json
from pathlib import Path
from typing import Any


def write_result(result: dict[str, Any], argv: list[str]) -> int:
    """Write ``result`` as indented JSON to ``argv[0]``, or print it without an argument.

    Returns:
        0, the script's exit code.
    """
    text = json.dumps(result, indent=1)
    if argv:
        Path(argv[0]).write_text(text + "\n")
    else:
        print(text)
    return 0
