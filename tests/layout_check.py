#!/usr/bin/env python3
"""The layout DESIGN.md §2 promises, checked from the sources alone.

- Every main() lives in a folder of executables (apps/, bench/, tests/), none in a library's folder.
- A library folder NAME builds the target vemx_NAME and keeps its public headers under include/vemx/NAME/.
- Folders depend one way: the graph of #include "vemx/NAME/..." between folders has no cycle, and no
  library folder includes from a folder of executables.

Usage: layout_check.py SOURCE_ROOT. Prints each broken rule and exits 1; prints the folders in dependency
order and exits 0 when every rule holds.
"""
import pathlib
import re
import sys

EXECUTABLE_FOLDERS = {"apps", "bench", "tests"}
NOT_CODE = {"build", "docker", "scripts", "docs", ".git", ".ci"}
MAIN = re.compile(r"^\s*(?:extern\s+\"C\"\s+)?int\s+main\s*\(", re.M)
INCLUDE = re.compile(r'^\s*#\s*include\s+[<"]vemx/([a-z0-9_]+)/', re.M)
LIBRARY = re.compile(r"add_library\(\s*([A-Za-z0-9_]+)")


def sources(folder):
    for path in folder.rglob("*"):
        if path.suffix in {".cpp", ".hpp", ".h", ".cc"} and path.is_file():
            yield path


def main():
    root = pathlib.Path(sys.argv[1]).resolve()
    folders = sorted(p for p in root.iterdir() if p.is_dir() and p.name not in NOT_CODE and not p.name.startswith("build")
                     and (p / "CMakeLists.txt").exists())
    libraries = [f for f in folders if f.name not in EXECUTABLE_FOLDERS]
    errors = []
    edges = {f.name: set() for f in folders}
    for folder in folders:
        for path in sources(folder):
            text = path.read_text(errors="replace")
            rel = path.relative_to(root)
            if folder in libraries and MAIN.search(text):
                errors.append(f"{rel}: a main() in the library folder {folder.name}/ (executables live in apps/)")
            for included in INCLUDE.findall(text):
                if included != folder.name:
                    edges[folder.name].add(included)
    names = {f.name for f in folders}
    for folder in libraries:
        targets = LIBRARY.findall((folder / "CMakeLists.txt").read_text())
        if f"vemx_{folder.name}" not in targets:
            errors.append(f"{folder.name}/CMakeLists.txt: builds {', '.join(targets) or 'no library'}, not vemx_{folder.name}")
        has_headers = (folder / "include").is_dir()
        if has_headers and not (folder / "include" / "vemx" / folder.name).is_dir():
            errors.append(f"{folder.name}/include: its public headers are not under include/vemx/{folder.name}/")
    for name, targets in edges.items():
        for target in sorted(targets):
            if target not in names:
                errors.append(f"{name}/ includes vemx/{target}/, which is no folder's")
            elif name not in EXECUTABLE_FOLDERS and target in EXECUTABLE_FOLDERS:
                errors.append(f"{name}/ includes from the executables' folder {target}/")
    # Kahn's algorithm: what remains once no folder without dependencies is left lies on a cycle.
    remaining = {n: {t for t in ts if t in names} for n, ts in edges.items()}
    order = []
    while True:
        ready = sorted(n for n, ts in remaining.items() if not ts)
        if not ready:
            break
        order += ready
        for n in ready:
            del remaining[n]
        for ts in remaining.values():
            ts.difference_update(ready)
    if remaining:
        errors.append("folders on a cycle: " + ", ".join(f"{n} -> {{{', '.join(sorted(ts))}}}" for n, ts in sorted(remaining.items())))
    for e in errors:
        print(e)
    if errors:
        return 1
    print("one way, in order: " + " ".join(order))
    return 0


if __name__ == "__main__":
    sys.exit(main())
