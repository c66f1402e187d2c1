"""What the explorer remembers between starts: recent files and whether the first-start hint was seen.

A small JSON file in the user's configuration folder
(``platformdirs.user_config_path("sss-explorer")``, or ``$SSS_CONFIG_DIR``),
written atomically. A missing, unreadable or damaged file means "nothing
remembered": preferences never stop the explorer from starting.

Examples
--------
>>> import tempfile
>>> from pathlib import Path
>>> from app.state.preferences import Preferences
>>> folder = Path(tempfile.mkdtemp())
>>> prefs = Preferences.load(folder / "preferences.json")
>>> (folder / "a.ply").write_text("ply")
3
>>> prefs.add_recent(folder / "a.ply")
>>> [Path(p).name for p in Preferences.load(folder / "preferences.json").recent]
['a.ply']
"""

from __future__ import annotations

import json
import os
from dataclasses import dataclass, field
from pathlib import Path

from sss_core.atomic import write_text
from sss_core.errors import SSSInputError

#: The environment variable that puts the preferences elsewhere (tests use it).
CONFIG_ENV = "SSS_CONFIG_DIR"
#: How many recent files the File menu lists.
MAX_RECENT = 8


def config_dir() -> Path:
    """The folder of the preferences file."""
    if os.environ.get(CONFIG_ENV):
        return Path(os.environ[CONFIG_ENV])
    import platformdirs

    return Path(platformdirs.user_config_path("sss-explorer"))


@dataclass
class Preferences:
    """Recent mesh and session files (newest first) and whether the first-start hint was used."""

    path: Path
    recent: list[str] = field(default_factory=list)
    hint_seen: bool = False

    @classmethod
    def load(cls, path: Path | None = None) -> Preferences:
        path = config_dir() / "preferences.json" if path is None else Path(path)
        try:
            data = json.loads(path.read_text(encoding="utf-8"))
        except (OSError, UnicodeDecodeError, json.JSONDecodeError, RecursionError):
            return cls(path)
        if not isinstance(data, dict):
            return cls(path)
        recent = data.get("recent", [])
        recent = [str(item) for item in recent if isinstance(item, str)] if isinstance(recent, list) else []
        return cls(path, recent[:MAX_RECENT], data.get("hint_seen") is True)

    def save(self) -> bool:
        """Write the file; False (and nothing changed on disk) when it cannot be written."""
        try:
            self.path.parent.mkdir(parents=True, exist_ok=True)
            write_text(self.path, json.dumps({"recent": self.recent, "hint_seen": self.hint_seen}, indent=2) + "\n")
        except (OSError, SSSInputError):
            return False
        return True

    def add_recent(self, path: str | os.PathLike[str]) -> None:
        """Put a file first in the recent list (once) and save."""
        name = str(Path(path).resolve())
        self.recent = [name, *[item for item in self.recent if item != name]][:MAX_RECENT]
        self.save()

    def existing_recent(self) -> list[Path]:
        """The recent files that still exist."""
        return [Path(item) for item in self.recent if Path(item).is_file()]

    def mark_hint_seen(self) -> None:
        if not self.hint_seen:
            self.hint_seen = True
            self.save()
