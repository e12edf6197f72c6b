"""mkdocs hook: the configuration reference, generated from the schemas and ``conf/``.

Every value is written once: the meaning of a key is the docstring or field comment of its schema
(``pipeline/core/config.py``, the dataclasses of ``pipeline/experiments/*.py``, the library's
``LearnerConfig``, ``CartPoleParams``, ``BallInterceptionParams``, ``ModelParams``), its value is
the one in the composed ``params.yaml`` (the full profile), and the comments of the ``conf/*.yaml``
lines that set it are quoted beside it, with the file. The page ``docs/configuration.md`` holds the
prose; this hook replaces its line ``MARKER`` with the tables. ``python docs/hooks/config_reference.py``
prints the generated Markdown.
"""

from __future__ import annotations

import dataclasses
import functools
import inspect
import re
import sys
import typing
from pathlib import Path
from typing import Any

import yaml

ROOT = Path(__file__).resolve().parents[2]
CONF = ROOT / "conf"
PARAMS = ROOT / "params.yaml"
MARKER = "<!-- generated: configuration reference -->"
ABSENT = "—"  # a key an instance of the schema does not have


# --- the schemas -------------------------------------------------------------------------------

def _import_pipeline():
    if str(ROOT) not in sys.path:
        sys.path.insert(0, str(ROOT))
    import pipeline.core.config
    import pipeline.experiments

    return pipeline.core.config, pipeline.experiments


def own_docstring(cls) -> str:
    """``cls``'s docstring, or '' where it is the one ``dataclass`` makes up (``Name(field: ...)``)."""
    doc = inspect.getdoc(cls) or ""
    return "" if doc.startswith(f"{cls.__name__}(") else doc


def summary(cls) -> str:
    """The first paragraph of ``cls``'s own docstring."""
    return own_docstring(cls).split("\n\n")[0].replace("\n", " ").strip()


def attribute_docs(cls) -> dict[str, str]:
    """The numpydoc ``Attributes`` section of ``cls``: field name -> description (type line included)."""
    doc = own_docstring(cls)
    m = re.search(r"^Attributes\n-+\n(.*?)(?=^\S[^\n]*\n-+\n|\Z)", doc, flags=re.MULTILINE | re.DOTALL)
    if not m:
        return {}
    found: dict[str, str] = {}
    names: list[str] = []
    for line in m.group(1).splitlines():
        if line and not line.startswith(" "):
            head, _, kind = line.partition(" : ")
            names = [n.strip() for n in head.split(",")]
            for n in names:
                found[n] = ""  # the type is the schema's annotation, shown in its own column
        elif line.strip() and names:
            for n in names:
                found[n] = (found[n] + " " + line.strip()).strip()
    return found


def comment_docs(cls) -> dict[str, str]:
    """Field comments in the class body: a trailing ``# ...`` or the comment lines just above a field."""
    try:
        source = inspect.getsource(cls)
    except (OSError, TypeError):
        return {}
    found: dict[str, str] = {}
    above: list[str] = []
    for line in source.splitlines()[1:]:
        stripped = line.strip()
        if stripped.startswith("#"):
            above.append(stripped[1:].strip())
            continue
        m = re.match(r"^\s{4}(\w+)\s*:\s*[^#]*?(?:#\s*(.*))?$", line)
        if m and not stripped.startswith(("def ", "@", '"')):
            text = " ".join(above + ([m.group(2)] if m.group(2) else []))
            if text:
                found[m.group(1)] = text
        above = []
    return found


@functools.cache
def field_docs(cls) -> dict[str, str]:
    """Every field's description: docstring attributes and source comments, base classes included."""
    docs: dict[str, str] = {}
    for klass in reversed([k for k in cls.__mro__ if dataclasses.is_dataclass(k)]):
        comments, attributes = comment_docs(klass), attribute_docs(klass)
        for name in set(comments) | set(attributes):
            docs[name] = " ".join(t for t in (attributes.get(name), comments.get(name)) if t)
    return docs


def is_dict_of_dataclass(hint) -> bool:
    args = typing.get_args(hint)
    return typing.get_origin(hint) is dict and len(args) == 2 and dataclasses.is_dataclass(args[1])


def type_name(hint) -> str:
    """A short name of a field's type (``list of float``, ``str or null``, ``mapping``)."""
    origin, args = typing.get_origin(hint), typing.get_args(hint)
    if hint is type(None):
        return "null"
    if origin is typing.Union:
        return " or ".join(type_name(a) for a in args)
    if origin in (list, tuple) or hint in (list, tuple):
        return f"list of {type_name(args[0])}" if args else "list"
    if origin is dict:
        return "mapping" if args[1] is Any else f"mapping of name to {type_name(args[1])}"
    if hint is Any:
        return "any"
    return getattr(hint, "__name__", str(hint))


# --- conf/: which file sets a key, and its comment --------------------------------------------

def _defaults(path: Path) -> list[str]:
    data = yaml.safe_load(path.read_text()) or {}
    return [e if isinstance(e, str) else next(iter(e.items())) for e in data.get("defaults", [])]


def _package_directive(path: Path) -> str | None:
    m = re.search(r"^# @package (\S+)", path.read_text(), flags=re.MULTILINE)
    return m.group(1) if m else None


@functools.cache
def sources(path: Path = CONF / "config.yaml", package: str = "") -> list[tuple[Path, str]]:
    """The files of the composition, in Hydra's order, each with the package its keys land in."""
    directive = _package_directive(path)
    if directive == "_global_":
        package = ""
    order: list[tuple[Path, str]] = []
    entries = _defaults(path)
    if "_self_" not in entries:
        entries = ["_self_"] + entries
    for entry in entries:
        if entry == "_self_":
            order.append((path, package))
            continue
        if isinstance(entry, str):
            continue
        target, option = entry
        if target.startswith("override ") or option is None:
            continue
        group, _, pkg = target.lstrip("/").partition("@")
        if group.startswith("hydra"):
            continue
        if pkg.startswith("_global_"):
            sub = pkg[len("_global_"):].lstrip(".")
        else:
            rel = pkg or group.replace("/", ".")
            sub = f"{package}.{rel}" if package else rel
        order += sources(CONF / group / f"{option}.yaml", sub)
    return order


def header_comment(path: Path) -> str:
    """The comment block at the top of a conf file (Hydra's ``@package`` directive left out)."""
    lines = []
    for line in path.read_text().splitlines():
        if not line.startswith("#"):
            break
        if not line.startswith("# @package"):
            lines.append(line[1:].strip())
    return " ".join(lines)


@functools.cache
def line_comments(path: Path) -> tuple[dict[str, str], set[str]]:
    """The keys a conf file sets (dotted, relative to its package) and the comment of each.

    A key's comment is its line's trailing comment, the comment lines just above it, and the
    trailing comments of the items of a block list under it.
    """
    comments: dict[str, str] = {}
    keys: set[str] = set()
    stack: list[tuple[int, str]] = []
    above: list[str] = []
    in_header = True
    last = None
    for raw in path.read_text().splitlines():
        stripped = raw.strip()
        if not stripped:
            above, in_header = [], False
            continue
        if stripped.startswith("#"):
            if not in_header:
                above.append(stripped[1:].strip())
            continue
        in_header = False
        indent = len(raw) - len(raw.lstrip())
        code, _, comment = _split_comment(stripped)
        if code.startswith("- "):  # a block-list item: its comment belongs to the list's key
            if last and comment:
                comments[last] = " ".join(filter(None, (comments.get(last), comment)))
            above = []
            continue
        key, _, value = code.partition(":")
        key = key.strip().strip('"')
        while stack and stack[-1][0] >= indent:
            stack.pop()
        dotted = ".".join([k for _, k in stack] + [key])
        stack.append((indent, key))
        last = dotted
        if dotted.split(".")[0] in ("defaults", "hydra"):
            above = []
            continue
        text = " ".join(above + ([comment] if comment else []))
        if text:
            comments[dotted] = text
        above = []
        keys.add(dotted)
        value = value.strip()
        if value:
            keys |= {f"{dotted}.{k}" for k in _flat(yaml.safe_load(value))}
    return comments, keys


def _split_comment(line: str) -> tuple[str, str, str]:
    quote = None
    for i, ch in enumerate(line):
        if ch in "\"'" and quote in (None, ch):
            quote = None if quote else ch
        elif ch == "#" and quote is None and (i == 0 or line[i - 1] in " \t"):
            return line[:i].rstrip(), "#", line[i + 1:].strip()
    return line, "", ""


def _flat(node, prefix: str = "") -> list[str]:
    if isinstance(node, dict) and node:
        return [k for key, v in node.items() for k in [f"{prefix}{key}"] + _flat(v, f"{prefix}{key}.")]
    return []


def conf_comments() -> dict[str, list[tuple[str, str]]]:
    """Full key -> [(conf file, comment)] for every comment of a line that sets the key."""
    found: dict[str, list[tuple[str, str]]] = {}
    for path, package in sources():
        comments, _ = line_comments(path)
        name = path.relative_to(CONF).as_posix()
        for key, text in comments.items():
            full = f"{package}.{key}" if package else key
            found.setdefault(full, []).append((name, text))
    return found


def setting_files() -> dict[str, str]:
    """Full key -> the conf file whose value the composition keeps (the last one to set it)."""
    last: dict[str, str] = {}
    for path, package in sources():
        _, keys = line_comments(path)
        for key in keys:
            last[f"{package}.{key}" if package else key] = path.relative_to(CONF).as_posix()
    return last


# --- the tables ----------------------------------------------------------------------------------

@dataclasses.dataclass
class Row:
    key: str                 # relative to the instance
    kind: str                # the type, '' for a raw mapping's entries
    doc: str                 # from the schema
    leaf: bool


@dataclasses.dataclass
class Group:
    """The instances of one schema class (``cartpole.policy``, ``robot.policy``, ...) in one table."""

    cls: type
    paths: list[str] = dataclasses.field(default_factory=list)
    nodes: list[dict] = dataclasses.field(default_factory=list)


def rows_of(cls, node: dict, rel: str = "") -> list[Row]:
    hints, docs = typing.get_type_hints(cls), field_docs(cls)
    rows: list[Row] = []
    for f in dataclasses.fields(cls):
        hint, key, value = hints[f.name], f"{rel}{f.name}", node.get(f.name)
        doc = docs.get(f.name, "")
        if dataclasses.is_dataclass(hint) and isinstance(value, dict):
            rows.append(Row(key, type_name(hint), " ".join(filter(None, (doc, summary(hint)))), False))
            rows += rows_of(hint, value, f"{key}.")
        elif is_dict_of_dataclass(hint) and isinstance(value, dict) and value:
            inner = typing.get_args(hint)[1]
            rows.append(Row(key, type_name(hint), " ".join(filter(None, (doc, summary(inner)))), False))
            for name, sub in value.items():
                rows += rows_of(inner, sub, f"{key}.{name}.")
        elif isinstance(value, dict) and value:
            rows.append(Row(key, type_name(hint), doc, False))
            rows += [Row(f"{key}.{k}", "", "", True) for k in _leaves(value)]
        else:
            rows.append(Row(key, type_name(hint), doc, True))
    return rows


def _leaves(node: dict, prefix: str = "") -> list[str]:
    out = []
    for key, value in node.items():
        if isinstance(value, dict) and value:
            out += _leaves(value, f"{prefix}{key}.")
        else:
            out.append(f"{prefix}{key}")
    return out


def lookup(node, dotted: str):
    for part in dotted.split("."):
        if not isinstance(node, dict) or part not in node:
            return ABSENT
        node = node[part]
    return node


def value_text(value) -> str:
    if value is ABSENT:
        return ABSENT
    text = yaml.safe_dump(value, default_flow_style=True, width=10**6).strip()
    text = text.removesuffix("\n...").removesuffix("...").strip()
    return f"`{text}`"


def md(text: str) -> str:
    """Docstring or comment text for a table cell: rst roles to code, Markdown specials escaped."""
    text = re.sub(r":\w+:`~?([^`]+)`", r"`\1`", text)
    text = text.replace("``", "`")
    parts = re.split(r"(`[^`]*`)", text)
    for i in range(0, len(parts), 2):
        parts[i] = (parts[i].replace("\\", "\\\\").replace("|", "\\|").replace("*", "\\*")
                    .replace("<", "&lt;").replace(">", "&gt;").replace("_", "\\_"))
    return "".join(parts).replace("\n", " ").strip()


def groups(params: dict) -> tuple[Group, list[Group]]:
    """The top level and every section of every experiment, grouped by schema class."""
    config, experiments = _import_pipeline()
    root = Group(config.RunConfig, [""], [params])
    found: dict[type, Group] = {}
    for name in params:
        if not isinstance(params[name], dict) or name in config.RunConfig.__dataclass_fields__:
            continue  # the top-level mappings (configured, generalised) are keys of the root's table
        schema = experiments.experiment_class(name).schema
        hints = typing.get_type_hints(schema)
        for f in dataclasses.fields(schema):
            hint, node = hints[f.name], params[name][f.name]
            optional = [a for a in typing.get_args(hint) if a is not type(None)]
            if typing.get_origin(hint) is typing.Union and len(optional) == 1 and dataclasses.is_dataclass(optional[0]):
                if node is None:  # an optional section set to null: nothing to list
                    continue
                hint = optional[0]
            if is_dict_of_dataclass(hint):
                inner = typing.get_args(hint)[1]
                for sub, subnode in node.items():
                    group = found.setdefault(inner, Group(inner))
                    group.paths.append(f"{name}.{f.name}.{sub}")
                    group.nodes.append(subnode)
            else:
                group = found.setdefault(hint, Group(hint))
                group.paths.append(f"{name}.{f.name}")
                group.nodes.append(node)
    return root, list(found.values())


def heading(group: Group) -> str:
    """``cartpole.demo`` for one instance; ``<exp>.learners.<name>`` for several."""
    if len(group.paths) == 1:
        return f"`{group.paths[0]}`"
    forms = []
    for path in group.paths:
        parts = ["<exp>"] + path.split(".")[1:]
        if len(parts) == 3:
            parts[2] = "<name>"
        forms.append("`" + ".".join(parts) + "`")
    return ", ".join(dict.fromkeys(forms))


def table(group: Group, comments: dict, files: dict) -> list[str]:
    """One Markdown table: a row per key, a value column per instance, the meaning last."""
    order: list[Row] = []  # every instance's rows, merged in order: a key only one has follows its predecessor
    leaves = []  # per instance, the keys that are values there (a mapping may be empty in one, full in another)
    for node in group.nodes:
        found = rows_of(group.cls, node)
        leaves.append({row.key for row in found if row.leaf})
        at = 0
        for row in found:
            keys = [r.key for r in order]
            if row.key in keys:
                at = keys.index(row.key) + 1
            else:
                order.insert(at, row)
                at += 1
    rows = {row.key: row for row in order}
    heads = ["value"] if group.paths == [""] else [f"`{p}`" for p in group.paths]
    out = ["| key | type | " + " | ".join(heads) + " | meaning |",
           "|---|---|" + "---|" * len(heads) + "---|"]
    for row in rows.values():
        full = [f"{p}.{row.key}" if p else row.key for p in group.paths]
        values = [value_text(lookup(n, row.key)) if row.key in keys else ("" if lookup(n, row.key) is not ABSENT
                                                                           else ABSENT)
                  for n, keys in zip(group.nodes, leaves)]
        notes: dict[str, list[str]] = {}
        for key in full:
            for name, text in comments.get(key, []):
                notes.setdefault(text, [])
                if name not in notes[text]:
                    notes[text].append(name)
        meaning = [md(row.doc)] if row.doc else []
        meaning += [f"`conf/{', conf/'.join(names)}`: {md(text)}" for text, names in notes.items()
                    if _plain(text) != _plain(row.doc)]
        set_in = sorted({files[k] for k in full if k in files})
        if row.leaf and set_in and not notes and not row.doc:
            meaning.append(f"(set in `conf/{', conf/'.join(set_in)}`)")
        out.append(f"| `{row.key}` | {row.kind} | " + " | ".join(values) + " | " + "<br>".join(meaning) + " |")
    return out


def _plain(text: str) -> str:
    return re.sub(r"\W+", " ", text).strip().lower()


def profile_table(params: dict) -> list[str]:
    """The keys the smoke profile changes, with their full-size and smoke values."""
    smoke = yaml.safe_load((CONF / "profile" / "smoke.yaml").read_text())
    out = ["| key | `full` | `smoke` |", "|---|---|---|"]
    for key in _leaves(smoke):
        out.append(f"| `{key}` | {value_text(lookup(params, key))} | {value_text(lookup(smoke, key))} |")
    return out


def group_options() -> list[str]:
    """Every option of every config group under ``conf/``, with the first sentence of its header."""
    out = ["| group | option | what |", "|---|---|---|"]
    for path in sorted(CONF.rglob("*.yaml")):
        rel = path.relative_to(CONF)
        if rel.parent == Path("."):
            continue
        text = header_comment(path)
        first = re.split(r"(?<=[.:;])\s", text, maxsplit=1)[0] if text else ""
        out.append(f"| `{rel.parent.as_posix()}` | `{path.stem}` | {md(first)} |")
    return out


def reference(params_path: Path = PARAMS) -> str:
    """The generated Markdown: the top level, every schema's table, the profiles, the groups."""
    params = yaml.safe_load(params_path.read_text())
    comments, files = conf_comments(), setting_files()
    root, found = groups(params)
    out = ["## Top level", "", f"Schema `{root.cls.__module__}.{root.cls.__name__}`: {md(summary(root.cls))}",
           "", *table(root, comments, files), ""]
    for group in found:
        cls = group.cls
        out += [f"## {heading(group)} ({cls.__name__})", ""]
        if len(group.paths) > 1:
            out += ["Instances: " + ", ".join(f"`{p}`" for p in group.paths) + ".", ""]
        out += [
                f"Schema `{cls.__module__}.{cls.__name__}`" + (f": {md(summary(cls))}" if summary(cls) else "."), ""]
        headers = [path.relative_to(CONF).as_posix() for path, package in sources()
                   if package in group.paths and header_comment(path)]
        headers = list(dict.fromkeys(headers))
        out += [f"- `conf/{name}`: {md(header_comment(CONF / name))}" for name in headers]
        out += ([""] if headers else []) + table(group, comments, files) + [""]
    out += ["## Profiles", "",
            "`conf/profile/full.yaml` is the values above; `conf/profile/smoke.yaml` (CI, `make smoke`) "
            "changes these:", "", *profile_table(params), "",
            "## Config groups", "", "The options of every group under `conf/`, with the first sentence "
            "of each file's header:", "", *group_options(), ""]
    return "\n".join(out)


def on_page_markdown(markdown, page, config, files):
    if page.file.src_uri == "configuration.md":
        if MARKER not in markdown:
            raise ValueError(f"docs/configuration.md lacks the line {MARKER!r} that the reference replaces")
        markdown = markdown.replace(MARKER, reference())
    return markdown


if __name__ == "__main__":
    print(reference())
