#!/usr/bin/env python3
"""Writes compassd.toml(5) from the config schema and the shipped config.

usage: gen_config_man.py CONFIG_SCHEMA_CC COMPASSD_TOML HEAD_IN TAIL_IN VERSION OUT

The keys, their kinds, ranges and allowed values come from Schema() in
src/config/config_schema.cc (read as text, so a cross build needs no program
built for the host); the default of every key and its comment from
config/compassd.toml, which test/config/shipped_config_test.cc holds to the
defaults of the structs (ParsesToTheDefaults) and to one commented line per
key (NamesEveryKeyWithAComment); the comment blocks above each table of that
file become the tables' paragraphs. A key of the schema missing from the
file, or a schema entry this script cannot read, is an error (exit 1): the
page never silently drops a key. test/man checks the built page names
every key of the compiled schema.
"""

import re
import sys


def fail(message):
    sys.stderr.write("gen_config_man.py: %s\n" % message)
    sys.exit(1)


def strip_comments(text):
    text = re.sub(r"/\*.*?\*/", "", text, flags=re.S)
    return re.sub(r"//[^\n]*", "", text)


def split_top(text, separator=","):
    """Splits at `separator` outside (), {}, [] and string literals."""
    parts, depth, current, quote = [], 0, [], None
    i = 0
    while i < len(text):
        ch = text[i]
        if quote:
            current.append(ch)
            if ch == "\\":
                current.append(text[i + 1])
                i += 1
            elif ch == quote:
                quote = None
        elif ch in "\"'":
            quote = ch
            current.append(ch)
        elif ch in "({[":
            depth += 1
            current.append(ch)
        elif ch in ")}]":
            depth -= 1
            current.append(ch)
        elif ch == separator and depth == 0:
            parts.append("".join(current).strip())
            current = []
        else:
            current.append(ch)
        i += 1
    if "".join(current).strip():
        parts.append("".join(current).strip())
    return parts


def call_parts(expr):
    m = re.match(r"^(\w+)\((.*)\)$", expr.strip(), re.S)
    if not m:
        return None, []
    return m.group(1), split_top(m.group(2))


def body_of(source, signature_regex):
    m = re.search(signature_regex, source)
    if not m:
        return None
    start = source.index("{", m.end() - 1)
    depth = 0
    for i in range(start, len(source)):
        if source[i] == "{":
            depth += 1
        elif source[i] == "}":
            depth -= 1
            if depth == 0:
                return source[start + 1:i]
    return None


def enum_names(source, function):
    body = body_of(source, r"EnumNames<\w+>& %s\(\) \{" % re.escape(function))
    if body is None:
        return None
    return re.findall(r'\{"([^"]+)",', body)


def constant_names(texts, constant):
    for text in texts:
        m = re.search(r"%s\[\]\s*=\s*\{([^}]*)\}" % re.escape(constant), text)
        if m:
            return re.findall(r'"([^"]+)"', m.group(1))
    return None


def number(text):
    text = text.strip()
    table = {"INT64_MAX": None, "kMaxOffsetUT": None}
    if text in table:
        return table[text]
    text = re.sub(r"(?<=\d)[uUlL]+$", "", text)
    try:
        value = float(text.replace("'", ""))
    except ValueError:
        return None
    return int(value) if value == int(value) and abs(value) < 1e15 else value


def fmt(v):
    if isinstance(v, float):
        return ("%g" % v)
    return str(v)


def range_text(expr, constants):
    name, args = call_parts(expr)
    if name not in ("Closed", "OpenClosed") or len(args) != 2:
        return None
    lo, hi = args
    values = []
    for a in (lo, hi):
        a = a.strip()
        negative = a.startswith("-")
        core = a.lstrip("-").strip()
        if core in constants:
            v = constants[core]
            values.append(-v if negative else v)
        else:
            v = number(a)
            if v is None:
                return None
            values.append(v)
    return "%s%s, %s]" % ("(" if name == "OpenClosed" else "[", fmt(values[0]), fmt(values[1]))


STRING_RULES = {
    "AnyString": None,
    "AbsolutePath": "an absolute path",
    "EmptyOrAbsolutePath": "empty or an absolute path",
    "LcmUrl": "an LCM URL (udpm://, memq://, file://...)",
    "LcmChannel": "an LCM channel name: printable ASCII, no spaces, at most 63 characters",
}


def parse_schema(path, extra_texts):
    source = open(path, encoding="utf-8").read()
    code = strip_comments(source)
    body = body_of(code, r"const std::vector<KeySpec>& Schema\(\) \{")
    if body is None:
        fail("%s: no Schema() function" % path)
    m = re.search(r"schema\s*=\s*\{(.*)\};", body, re.S)
    if not m:
        fail("%s: Schema() has no 'schema = {...};' list" % path)
    constants = {}
    for name, value in re.findall(r"constexpr\s+double\s+(\w+)\s*=\s*([-\d.eE+]+)", code):
        constants[name] = number(value)
    for text in extra_texts:
        for name, value in re.findall(r"constexpr\s+double\s+(\w+)\s*=\s*([-\d.eE+]+)",
                                      strip_comments(text)):
            constants.setdefault(name, number(value))
    keys = []
    for entry in split_top(m.group(1)):
        kind, args = call_parts(entry)
        if kind is None or not args:
            fail("%s: cannot read the schema entry %r" % (path, entry[:80]))
        km = re.match(r"^(KEY|KEY_AS)\(\s*([\w.]+)", args[0])
        if not km:
            fail("%s: the entry %r does not start with KEY(...)" % (path, entry[:80]))
        key = km.group(2)
        rest = args[1:]
        notes = [a.strip()[1:-1] for a in rest if a.strip().startswith('"')]
        rest = [a for a in rest if not a.strip().startswith('"')]
        spec = {"key": key, "kind": kind, "note": " ".join(n.strip() for n in notes)}
        if kind == "Number":
            spec["type"] = "number"
            spec["range"] = range_text(rest[0], constants) if rest else None
        elif kind == "Integer":
            spec["type"] = "integer"
            lo, hi = number(rest[0]), number(rest[1])
            spec["range"] = "[%s, %s]" % (fmt(lo), fmt(hi)) if hi is not None else \
                "%s or more" % fmt(lo)
        elif kind == "Vector3":
            spec["type"] = "array of 3 numbers"
            r = range_text(rest[0], constants) if rest else None
            spec["range"] = ("each in " + r) if r else None
        elif kind == "Matrix3":
            spec["type"] = "3×3 matrix (array of 3 rows of 3 numbers)"
            r = range_text(rest[0], constants) if rest else None
            rule = rest[1].strip() if len(rest) > 1 else ""
            extra = {"Orthonormal": "orthonormal (a rotation or an axis flip) within 1e-3",
                     "WellConditioned": "condition number at most 10"}.get(rule)
            spec["range"] = ", ".join(x for x in (("each element in " + r) if r else None, extra)
                                      if x)
        elif kind == "Bool":
            spec["type"] = "boolean"
            spec["range"] = "true or false"
        elif kind == "Switch":
            spec["type"] = "boolean"
            spec["range"] = "true or false (also 1 or 0)"
        elif kind == "String":
            spec["type"] = "string"
            spec["range"] = STRING_RULES.get(rest[0].strip() if rest else "AnyString")
        elif kind == "Enum":
            fm = re.match(r"(\w+)\(\)", rest[0].strip()) if rest else None
            names = enum_names(code, fm.group(1)) if fm else None
            if not names:
                fail("%s: cannot find the names of %s (%s)" % (path, key, entry[:80]))
            spec["type"] = "string"
            spec["range"] = "one of " + ", ".join('"%s"' % n for n in names)
        elif kind == "Choice":
            cm = re.match(r"Names\((\w+)\)", rest[0].strip()) if rest else None
            names = constant_names([code] + extra_texts, cm.group(1)) if cm else None
            if not names:
                fail("%s: cannot find the allowed values of %s" % (path, key))
            spec["type"] = "string"
            spec["range"] = "one of " + ", ".join('"%s"' % n for n in names)
        elif kind == "I2cAddress":
            spec["type"] = "integer"
            spec["range"] = "a 7-bit I²C address 0x03-0x77, or 0 for the chip's usual one"
        else:
            fail("%s: unknown schema entry kind %s (for %s): teach gen_config_man.py" %
                 (path, kind, key))
        keys.append(spec)
    return keys


def parse_toml(path):
    """Per key: (default text, comment); per table: its paragraph."""
    values, tables, order = {}, {}, []
    table, pending = "", []
    for line in open(path, encoding="utf-8"):
        line = line.rstrip("\n")
        stripped = line.strip()
        if not stripped:
            pending.append("")
            continue
        if stripped.startswith("#"):
            pending.append(stripped[1:].strip())
            continue
        m = re.match(r"^\[([\w.]+)\]\s*(?:#\s*(.*))?$", stripped)
        if m:
            table = m.group(1)
            paragraph = []
            for p in reversed(pending):  # the comment block right above
                if p == "":
                    if paragraph:
                        break
                    continue
                paragraph.insert(0, p)
            if m.group(2):
                paragraph.append(m.group(2))
            tables[table] = " ".join(paragraph)
            order.append(table)
            pending = []
            continue
        pending = []
        m = re.match(r"^([\w]+)\s*=\s*(.*)$", stripped)
        if not m:
            continue
        name, rest = m.group(1), m.group(2)
        value, comment = split_value_comment(rest)
        values[(table + "." if table else "") + name] = (value, comment)
    return values, tables, order


def split_value_comment(rest):
    quote = None
    for i, ch in enumerate(rest):
        if quote:
            if ch == "\\":
                continue
            if ch == quote:
                quote = None
        elif ch in "\"'":
            quote = ch
        elif ch == "#":
            return rest[:i].strip(), rest[i + 1:].strip()
    return rest.strip(), ""


def roff(text):
    """Plain text → roff: backslashes, leading dots/quotes, hyphens as \\-
    in option-like words, and typographic symbols as roff escapes."""
    text = text.replace("\\", "\\e")
    text = re.sub(r"(?<![\w\\])-", r"\\-", text)
    replacements = [
        ("µ", "\\(mc"), ("°", "\\(de"), ("²", "\\(S2"), ("σ", "\\(*s"), ("ρ", "\\(*r"),
        ("α", "\\(*a"), ("≈", "\\(~="), ("→", "\\(->"), ("−", "\\-"), ("×", "\\(mu"),
        ("·", "\\(md"), ("–", "\\(en"), ("—", "\\(em"), ("≤", "\\(<="), ("≥", "\\(>="),
        ("Δ", "\\(*D"), ("±", "\\(+-"), ("…", "..."), ("’", "'"), ("“", "\""), ("”", "\""),
    ]
    for a, b in replacements:
        text = text.replace(a, b)
    out = []
    for ch in text:
        if ord(ch) > 127:
            out.append("\\[u%04X]" % ord(ch))
        else:
            out.append(ch)
    text = "".join(out)
    if text[:1] in (".", "'"):
        text = "\\&" + text
    return text


def main():
    if len(sys.argv) != 7:
        fail("usage: gen_config_man.py CONFIG_SCHEMA_CC COMPASSD_TOML HEAD_IN TAIL_IN VERSION OUT")
    schema_path, toml_path, head_path, tail_path, version, out_path = sys.argv[1:]
    import os
    config_dir = os.path.dirname(schema_path)
    extra = []
    for name in ("config.h",):
        p = os.path.join(config_dir, name)
        if os.path.exists(p):
            extra.append(open(p, encoding="utf-8").read())
    keys = parse_schema(schema_path, extra)
    values, tables, order = parse_toml(toml_path)
    missing = [k["key"] for k in keys if k["key"] not in values]
    if missing:
        fail("%s: keys of the schema missing from %s: %s" % (schema_path, toml_path,
                                                              ", ".join(missing)))
    page = [open(head_path, encoding="utf-8").read().replace("@VERSION@", version).rstrip("\n")]
    by_table = {}
    for k in keys:
        by_table.setdefault(k["key"].rsplit(".", 1)[0], []).append(k)
    seen = [t for t in order if t in by_table] + [t for t in by_table if t not in order]
    for table in seen:
        page.append(".SS \"[%s]\"" % table)
        if tables.get(table):
            page.append(roff(tables[table]))
        for k in by_table[table]:
            default, comment = values[k["key"]]
            name = k["key"].rsplit(".", 1)[1]
            page.append(".TP")
            page.append(".BR \"%s\" \" = %s\"" % (roff(name), roff(default).replace('"', '\\(dq')))
            if comment:
                page.append(roff(comment) + ("" if comment.endswith(".") else "."))
            allowed = k["type"]
            if k.get("range"):
                allowed += ", " + k["range"]
            if k.get("note"):
                allowed += " " + k["note"].strip()
            page.append(".br")
            page.append("Type: %s." % roff(allowed))
    page.append(open(tail_path, encoding="utf-8").read().replace("@VERSION@", version).rstrip("\n"))
    with open(out_path + ".tmp", "w", encoding="utf-8") as f:
        f.write("\n".join(page) + "\n")
    os.replace(out_path + ".tmp", out_path)


if __name__ == "__main__":
    main()
