"""Configuration files read safely: size limit, UTF-8, malformed YAML, duplicate keys, alias bombs.

Used for compressor files (:mod:`.params`), scenarios and sweep specifications alike; every
failure is a :class:`~compressor_vib_ros.model.schema.ConfigError` naming the file.
"""

from __future__ import annotations

from pathlib import Path

import yaml

from .schema import ConfigError

MAX_FILE_BYTES = 1 << 20  # a compressor file is a few kB
MAX_ALIASES = 1000
MAX_NODES = 100_000  # YAML nodes after expanding aliases (the default file has ~300)


def read_text(path: Path, what: str, max_bytes: int | None = None) -> str:
    """A configuration file's UTF-8 text; ConfigError if unreadable, too large or not UTF-8."""
    source, limit = str(path), MAX_FILE_BYTES if max_bytes is None else max_bytes
    try:
        with path.open('rb') as fh:
            data = fh.read(limit + 1)
    except OSError as exc:
        raise ConfigError([f'cannot read file: {exc.strerror or exc}'], source) from exc
    if len(data) > limit:
        raise ConfigError([f'file larger than {limit} bytes: not {what}'], source)
    try:
        return data.decode('utf-8')
    except UnicodeDecodeError as exc:
        raise ConfigError([f'not UTF-8 text: {exc}'], source) from exc


def parse_yaml(
    text: str, source: str = '<config>', loader_class=yaml.SafeLoader
) -> tuple[object, list[str]]:
    """Parse one YAML document safely: (data, duplicate-key problems); ConfigError if unusable.

    ``yaml.safe_load`` shares aliased nodes, so an alias bomb parses quickly but any code walking
    the result expands it; the node graph is therefore measured before construction.
    """
    loader = loader_class(text)
    loader.name = source  # YAML error marks name the file
    try:
        node = loader.get_single_node()
        if node is None:
            return None, []
        problems = _node_problems(node)
        return loader.construct_document(node), problems
    except ConfigError as exc:
        raise ConfigError(exc.problems, source) from None
    except yaml.YAMLError as exc:
        raise ConfigError([f'malformed YAML: {exc}'], source) from None
    except RecursionError:
        raise ConfigError(['malformed YAML: nested too deeply'], source) from None
    except (
        ValueError,
        TypeError,
        AttributeError,
        OverflowError,
    ) as exc:  # bad !!tag / timestamp values
        raise ConfigError([f'malformed YAML: cannot construct a value: {exc}'], source) from None
    finally:
        loader.dispose()


def _children(node: yaml.Node) -> list[yaml.Node]:
    if isinstance(node, yaml.SequenceNode):
        return node.value
    if isinstance(node, yaml.MappingNode):
        return [n for kv in node.value for n in kv]
    return []


def _duplicate_keys(node: yaml.Node) -> list[str]:
    """The keys a mapping node repeats (YAML keeps only the last value), one problem each."""
    if not isinstance(node, yaml.MappingNode):
        return []
    seen, problems = {}, []
    for key, _ in node.value:
        if isinstance(key, yaml.ScalarNode) and key.tag != 'tag:yaml.org,2002:merge':
            ident = (key.tag, key.value)
            if ident in seen:
                problems.append(
                    f'line {key.start_mark.line + 1}: duplicate key {key.value!r} '
                    f'(first on line {seen[ident] + 1}); YAML keeps only the last'
                )
            seen.setdefault(ident, key.start_mark.line)
    return problems


def _node_problems(root: yaml.Node) -> list[str]:
    """Duplicate mapping keys of a composed YAML graph; ConfigError for alias bombs/cycles.

    Iterative DFS: a node reached again after it was finished is an alias, one reached while it
    is still open is a recursive alias. Sizes are the node counts with aliases expanded.
    """
    size: dict[int, int] = {}
    open_nodes: set[int] = set()
    aliases, problems = 0, []
    stack = [(root, False)]
    while stack:
        node, leaving = stack.pop()
        if leaving:
            open_nodes.discard(id(node))
            size[id(node)] = 1 + sum(size[id(c)] for c in _children(node))
            if size[id(node)] > MAX_NODES:
                raise ConfigError(
                    [
                        f'line {node.start_mark.line + 1}: more than {MAX_NODES} YAML nodes once '
                        f'aliases are expanded (alias bomb?)'
                    ]
                )
            continue
        if id(node) in size:
            aliases += 1
            if aliases > MAX_ALIASES:
                raise ConfigError([f'more than {MAX_ALIASES} YAML aliases (alias bomb?)'])
            continue
        if id(node) in open_nodes:
            raise ConfigError(
                [
                    f'line {node.start_mark.line + 1}: recursive YAML alias (a value contains '
                    f'itself)'
                ]
            )
        open_nodes.add(id(node))
        problems += _duplicate_keys(node)
        stack.append((node, True))
        stack.extend((c, False) for c in reversed(_children(node)))
    return problems
