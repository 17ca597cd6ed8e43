"""Reading mission files and their includes: YAML with locations, includes kept inside their folder."""

from __future__ import annotations

import os
from pathlib import Path

from ...common.errors import Location, UserError
from ...common.yamlsrc import LMap, load_yaml_file, loc_of
from ..model import (
    IncludeFile,
)
from .specs import BUNDLED_MISSIONS, LIBRARY_PREFIX


class FileReading:
    """Reads a mission file and the files it includes (the loader's first part)."""

    def read(self, path: Path, display: str) -> LMap | None:
        try:
            data, errs = load_yaml_file(path, display)
        except UserError as exc:
            self.errors.extend(exc.diagnostics)
            return None
        self.errors.extend(errs)
        self.files.append(display)
        if data is None and not errs:
            self.error(Location(display, 1, 1), "empty-file", "the file is empty")
        if data is not None and not isinstance(data, LMap):
            self.error(Location(display, 1, 1), "not-a-mapping", "the file must be a mapping of sections")
            return None
        return data

    def include(self, data: LMap, paths: list[str], owner: Path, seen: set[Path] | None = None) -> None:
        seen = seen if seen is not None else {self.path.resolve()}
        raw = data.get("include")
        for i, rel in enumerate(paths):
            where = loc_of(raw, i, data.loc)
            if rel.startswith(LIBRARY_PREFIX):  # the bundled shared subtrees, from a mission anywhere
                target = (BUNDLED_MISSIONS / rel[len(LIBRARY_PREFIX) :]).resolve()
                root = BUNDLED_MISSIONS.resolve()
            else:
                target = (owner.parent / rel).resolve()
                in_library = owner.resolve().is_relative_to(BUNDLED_MISSIONS.resolve())
                root = BUNDLED_MISSIONS.resolve() if in_library else self.root  # library files include each other
            if not target.is_relative_to(root):
                self.error(
                    where,
                    "include-outside",
                    f"include '{rel}' leaves the mission's folder {self.root}",
                    "keep shared subtrees in the mission's folder or below it; the bundled ones are "
                    "included as shelterbot:shared/collect.yaml",
                )
                continue
            if target in seen:
                continue
            seen.add(target)
            if not target.exists():
                self.error(where, "include-missing", f"included file '{rel}' does not exist")
                continue
            display = rel if rel.startswith(LIBRARY_PREFIX) else os.path.normpath(owner.parent / rel)
            inc = self.read(target, display)
            if inc is None:
                continue
            section = self.validate(IncludeFile, inc, "an included file") or {}
            self.declare_keys(inc.get("blackboard"), section.get("blackboard") or {}, display)
            self.add_subtrees(inc, section.get("subtrees") or {}, display)
            self.include(inc, section.get("include") or [], target, seen)
