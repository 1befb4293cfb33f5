#!/usr/bin/env python
"""Move values out of config/schema.py: configs/base.yaml is the one source of every value.

The schema declares each field's type, whether a scale profile may change it, and its help:

    learning_rate: float = const("Adam (Sec. 5.1)")          # new style: no value
    num_envs: int = scale("parallel worlds (Sec. 5.1)")
    reward: HOIRewardConfig                                   # a nested section

An old-style field carries a value as well, ``const(<value>, "help")`` / ``scale(<value>, "help")``
(or a plain default, or ``field(default_factory=Section)`` for a section). This script rewrites
every old-style field into the new style *after* checking that its value equals the one in
``configs/base.yaml`` at every dotted key where the field's class is used (``PriorConfig`` sits at
hand_prior, body_prior and fullbody_prior). A field whose value disagrees with base.yaml, or whose
key base.yaml lacks, is reported and left as it is (exit status 1): fix base.yaml (the value that
ran was always base.yaml's, since the loader reads every field from it), then run the script again.
``--accept-yaml`` rewrites disagreeing fields anyway, keeping base.yaml's value (the behaviour of
every run so far). Floats equal to 1e-9 relative count as equal (``1.0 / 15.0`` vs 0.0666666666666667);
an empty ``{}`` / ``[]`` in the schema where base.yaml has entries is a type placeholder (converted).

Idempotent: a second run changes nothing. It reads schema.py as text (ast), never imports it, so
it works on a schema that does not import (e.g. right after a merge).

    python scripts/schema_values_to_yaml.py            # rewrite src/fullbody_grasp/config/schema.py
    python scripts/schema_values_to_yaml.py --check    # report only; exit 1 while any field has a value
"""
from __future__ import annotations

import argparse
import ast
import json
import math
import sys
from dataclasses import dataclass, field
from pathlib import Path

import yaml

ROOT = Path(__file__).resolve().parents[1]
SCHEMA = ROOT / "src/fullbody_grasp/config/schema.py"
BASE = ROOT / "configs/base.yaml"
MAX_LINE = 120
KINDS = ("const", "scale")
_SAFE = {"__builtins__": {}, "list": list, "range": range, "dict": dict, "tuple": tuple, "float": float,
         "int": int}


@dataclass
class Report:
    converted: list = field(default_factory=list)    # dotted keys rewritten
    rounded: list = field(default_factory=list)      # equal up to float rounding
    disagree: list = field(default_factory=list)     # (key, schema value, base.yaml value)
    accepted: list = field(default_factory=list)     # disagreeing, rewritten with --accept-yaml
    placeholders: list = field(default_factory=list) # schema {} / [] standing for base.yaml's value
    missing: list = field(default_factory=list)      # (key, schema value)
    problems: list = field(default_factory=list)     # free text
    new_style: int = 0
    migrated: list = field(default_factory=list)     # structural steps (migrate)

    @property
    def ok(self) -> bool:
        return not (self.disagree or self.missing or self.problems)


def _is_dataclass(node: ast.ClassDef) -> bool:
    for d in node.decorator_list:
        d = d.func if isinstance(d, ast.Call) else d
        if (isinstance(d, ast.Name) and d.id == "dataclass") or (isinstance(d, ast.Attribute) and d.attr == "dataclass"):
            return True
    return False


def _classes(tree: ast.Module) -> dict:
    return {n.name: n for n in tree.body if isinstance(n, ast.ClassDef) and _is_dataclass(n)}


def _fields(cls: ast.ClassDef) -> list:
    return [s for s in cls.body if isinstance(s, ast.AnnAssign) and isinstance(s.target, ast.Name)]


def _ann_name(node) -> str:
    if isinstance(node, ast.Name):
        return node.id
    if isinstance(node, ast.Constant) and isinstance(node.value, str):
        return node.value
    return ""


def _section_of(stmt: ast.AnnAssign, classes: dict):
    """The dataclass a field holds (a section), else None."""
    name = _ann_name(stmt.annotation)
    if name in classes:
        return name
    v = stmt.value
    if isinstance(v, ast.Call) and isinstance(v.func, ast.Name) and v.func.id == "field":
        for kw in v.keywords:
            if kw.arg == "default_factory" and isinstance(kw.value, ast.Name) and kw.value.id in classes:
                return kw.value.id
    return None


def _paths(classes: dict, root: str = "Config") -> dict:
    """class name -> every dotted prefix where it is used ('' for Config itself)."""
    out: dict = {}

    def walk(cname: str, prefix: str, depth: int = 0):
        if depth > 20:
            return
        out.setdefault(cname, []).append(prefix)
        for s in _fields(classes[cname]):
            sub = _section_of(s, classes)
            if sub:
                walk(sub, f"{prefix}{s.target.id}.", depth + 1)

    if root in classes:
        walk(root, "")
    return out


def _call_kind(v) -> str:
    if isinstance(v, ast.Call) and isinstance(v.func, ast.Name) and v.func.id in KINDS:
        return v.func.id
    return ""


def split_call(v: ast.Call):
    """(value node or None, help node or None) of a const/scale call; value None = new style."""
    kw = {k.arg: k.value for k in v.keywords}
    args = list(v.args)
    value = kw.get("default")
    help_node = kw.get("help")
    if len(args) >= 2:
        value, help_node = args[0], args[1]
    elif len(args) == 1:
        a = args[0]
        if help_node is None and value is None and isinstance(a, ast.Constant) and isinstance(a.value, str):
            help_node = a          # const("help"): new style
        else:
            value = a
    return value, help_node


def _lookup(base: dict, dotted: str):
    cur = base
    for k in dotted.split("."):
        if not isinstance(cur, dict) or k not in cur:
            return False, None
        cur = cur[k]
    return True, cur


def _equal(a, b, rounded: list) -> bool:
    if isinstance(a, bool) or isinstance(b, bool):
        return a is b if isinstance(a, bool) and isinstance(b, bool) else False
    if isinstance(a, (int, float)) and isinstance(b, (int, float)):
        if a == b:
            return True
        if isinstance(a, float) or isinstance(b, float):
            if math.isclose(a, b, rel_tol=1e-9, abs_tol=0.0):
                rounded.append((a, b))
                return True
        return False
    if isinstance(a, (list, tuple)) and isinstance(b, (list, tuple)):
        return len(a) == len(b) and all(_equal(x, y, rounded) for x, y in zip(a, b))
    if isinstance(a, dict) and isinstance(b, dict):
        return set(a) == set(b) and all(_equal(a[k], b[k], rounded) for k in a)
    return a == b


def _help_literal(text: str, indent: int, head: int) -> str:
    """A double-quoted literal of ``text``, split into implicitly concatenated pieces so that no
    line passes MAX_LINE (``head``: columns before the literal on the first line)."""
    def lit(s: str) -> str:
        return json.dumps(s, ensure_ascii=False)

    if head + len(lit(text)) + 1 <= MAX_LINE:
        return lit(text)
    words = text.split(" ")
    pieces, cur, width = [], "", MAX_LINE - head - 3
    for i, w in enumerate(words):
        w = w + (" " if i < len(words) - 1 else "")
        if cur and len(lit(cur + w)) > width:
            pieces.append(cur)
            cur, width = w, MAX_LINE - indent - 3
        else:
            cur += w
    pieces.append(cur)
    return ("\n" + " " * indent).join(lit(p) for p in pieces)


def _line_offsets(src: str) -> list:
    offs, n = [0], 0
    for line in src.splitlines(keepends=True):
        n += len(line)
        offs.append(n)
    return offs



# ---- one-time migration of the schema's structure (issue 14), applied before the values are moved --------
# (idempotent: a schema that has it already is left alone). Running the script on an old-style schema.py
# (e.g. main's after merging branches that predate issue 14) gives the same file as the branch that made it.
PREAMBLE = '"""Typed configuration: one dataclass per concern. Types, permissions and help only: no values.\n\nEvery value lives in ``configs/base.yaml``, once, with the paper equation/table (or the decision)\nit comes from; ``config.loader`` builds the typed ``Config`` from it and fails, naming the file and\nthe dotted key, when base.yaml lacks a field or has one the schema does not declare. A field here\nsays only its type, whether a scale profile may change it, and what it means:\n\n    learning_rate: float = const("Adam step (Sec. 5.1)")     # a constant of the method\n    num_envs: int = scale("parallel worlds")                  # a scale key: profiles may change it\n    reward: HOIRewardConfig                                   # a nested section\n\nFields marked ``scale()`` are the only ones a scale profile (``configs/profiles/*.yaml``) may\nchange; ablation variants (``configs/ablations/*.yaml``) may change only the ``variant`` section.\nAn old-style field that still carries a value (``const(0.5, "help")``) loads (base.yaml\'s value is\nthe one used) but fails ``tests/config/test_config.py``: ``python scripts/schema_values_to_yaml.py``\nmoves it to the new style after checking that base.yaml holds the same value.\n"""\nfrom __future__ import annotations\n\nfrom dataclasses import MISSING, dataclass, field\nfrom typing import Any, Optional\n\nLEGACY = "legacy_value"   # metadata key: the value an old-style field still carries (see the module doc)\n\n\ndef _declare(is_scale: bool, args: tuple, help: Optional[str]) -> Any:\n    """A field with no default: the loader fills every field from configs/base.yaml."""\n    meta: dict = {"scale": is_scale}\n    if help is None and len(args) == 1 and isinstance(args[0], str):\n        help, args = args[0], ()                      # new style: const("help")\n    if len(args) == 2 and help is None:\n        (value, help), args = args, ()                # old style: const(value, "help")\n        meta[LEGACY] = value\n    elif len(args) == 1:                              # old style: const(value) / const(value, help=...)\n        meta[LEGACY] = args[0]\n    elif args:\n        raise TypeError(f"const()/scale() take the help text only (got {len(args)} arguments); the value goes "\n                        "in configs/base.yaml")\n    meta["help"] = help or ""\n    return field(default=MISSING, metadata=meta)\n\n\ndef scale(*args: Any, help: Optional[str] = None) -> Any:\n    """A field a scale profile may override (sizes, counts, iterations, devices): ``scale("help")``."""\n    return _declare(True, args, help)\n\n\ndef const(*args: Any, help: Optional[str] = None) -> Any:\n    """A constant of the method, fixed across profiles: ``const("help")``."""\n    return _declare(False, args, help)\n\n\n'
PPO_CLASS = '@dataclass\nclass PPOConfig:\n    """PPO as rsl-rl runs it (OnPolicyRunner + PPO): each field is named as rsl-rl\'s own config key. One\n    builder (rl.train.build_train_cfg) turns it into the train config of the priors and of the HOI policy."""\n    num_steps_per_env: int = const("rollout horizon per update (runner key num_steps_per_env)")\n    save_interval: int = scale("checkpoint every N iterations (runner key save_interval)")\n    learning_rate: float = const("Adam step (algorithm key learning_rate)")\n    schedule: str = const("\'fixed\' (the paper\'s constant learning rate) or rsl-rl\'s \'adaptive\' (KL-based)")\n    gamma: float = const("discount")\n    lam: float = const("GAE lambda")\n    num_learning_epochs: int = const("passes over each rollout")\n    num_mini_batches: int = scale("minibatches per epoch (sized with num_envs x num_steps_per_env)")\n    clip_param: float = const("PPO ratio clip")\n    value_loss_coef: float = const("value-loss weight")\n    entropy_coef: float = const("entropy bonus")\n    max_grad_norm: float = const("gradient-norm clip (rsl-rl always clips)")\n    use_clipped_value_loss: bool = const("PPO-clipped value loss")\n    actor_hidden_dims: list = const("actor MLP hidden sizes (actor key hidden_dims)")\n    critic_hidden_dims: list = const("critic MLP hidden sizes (critic key hidden_dims)")\n    activation: str = const("MLP activation (actor/critic key activation)")\n    obs_normalization: bool = const("running mean/std of the policy inputs (actor/critic key obs_normalization)")\n    init_std: float = const("constant action std (distribution_cfg init_std; learn_std off)")\n\n\n'
PPO_MOVED = ("steps_per_env", "learning_rate", "gamma", "lam", "actor_hidden", "action_std", "num_mini_batches",
             "num_learning_epochs", "save_interval", "critic_hidden", "activation", "obs_normalization", "clip_param",
             "value_loss_coef", "use_clipped_value_loss", "entropy_coef", "max_grad_norm")
PPO_USERS = ("PriorConfig", "HOIConfig")
VARIANT_HELP = {'name': "the variant's name = its file configs/ablations/<name>.yaml (set by the loader)", 'decoupling': 'Tab. 3: separate body and hand priors (else one full-body prior)', 'two_stage': 'Tab. 3: stage 1 with the object fixed, then stage 2 with it free (else stage 2 only)', 'target_guidance': 'Tab. 3: the target-guidance loss L_xi (Sec. 4.2)'}


def migrate(src: str) -> tuple[str, list]:
    """The new preamble (const/scale without values), PPOConfig and the ``ppo`` sections, the variant helps."""
    done = []
    if "def _declare(" not in src:
        start = src.index("\n@dataclass\n") + 1
        src = PREAMBLE + src[start:]
        done.append("preamble: const()/scale() take the help only")
    if "class PPOConfig" not in src and "@dataclass\nclass PriorConfig:" in src:
        src = src.replace("@dataclass\nclass PriorConfig:", PPO_CLASS + "@dataclass\nclass PriorConfig:", 1)
        done.append("PPOConfig added")
    tree = ast.parse(src)
    cut, add = [], []
    for cls in (n for n in tree.body if isinstance(n, ast.ClassDef) and n.name in PPO_USERS):
        names = [s.target.id for s in _fields(cls)]
        for s in _fields(cls):
            if s.target.id in PPO_MOVED:
                cut.append((s.lineno, s.end_lineno))
                done.append(f"{cls.name}.{s.target.id} -> {cls.name}.ppo")
        if "ppo" not in names:
            after = next((s for s in _fields(cls) if s.target.id == "max_iterations"), _fields(cls)[0])
            add.append(after.end_lineno)
    lines = src.splitlines(keepends=True)
    for ln in sorted(add, reverse=True):
        lines.insert(ln, "    ppo: PPOConfig\n")
        cut = [(a + (a > ln), b + (b > ln)) for a, b in cut]
    for a, b in sorted(cut, reverse=True):
        del lines[a - 1:b]
    return "".join(lines), done


def fill_helps(src: str, done: list) -> str:
    """Help of the variant switches (plain defaults before issue 14, so const("") after the conversion)."""
    for name, text in VARIANT_HELP.items():
        old = f'    {name}: %s = const("")\n'
        for tp in ("str", "bool"):
            if old % tp in src:
                src = src.replace(old % tp, f"    {name}: {tp} = const({json.dumps(text)})\n")
                done.append(f"VariantConfig.{name}: help")
    return src


def convert(src: str, base: dict, accept_yaml: bool = False) -> tuple[str, Report]:
    """The new-style schema text and what was done."""
    src, migrated = migrate(src)
    tree = ast.parse(src)
    classes = _classes(tree)
    paths = _paths(classes)
    rep = Report(migrated=migrated)
    if "Config" not in classes:
        rep.problems.append("schema has no 'Config' dataclass (the root of the config)")
    offs = _line_offsets(src)
    edits = []   # (start, end, text)

    def pos(line, col):
        return offs[line - 1] + col

    for cname, cls in classes.items():
        prefixes = paths.get(cname)
        if not prefixes:
            rep.problems.append(f"{cname}: dataclass not reachable from Config (add it as a section or remove it)")
            continue
        for s in _fields(cls):
            name = s.target.id
            keys = [p + name for p in prefixes]
            sub = _section_of(s, classes)
            if sub:
                if s.value is not None:   # field(default_factory=Section) -> a plain annotation
                    ann = ast.get_source_segment(src, s.annotation)
                    edits.append((pos(s.annotation.end_lineno, s.annotation.end_col_offset),
                                  pos(s.value.end_lineno, s.value.end_col_offset), ""))
                    rep.converted.append(f"{keys[0]} (section {ann})")
                continue
            kind = _call_kind(s.value)
            if s.value is None:
                rep.problems.append(f"{cname}.{name} ({', '.join(keys)}): no const(...)/scale(...); declare "
                                    f"`{name}: <type> = const(\"help\")` (or scale)")
                continue
            if kind:
                value_node, help_node = split_call(s.value)
                if value_node is None:
                    rep.new_style += 1
                    continue
            elif isinstance(s.value, ast.Call) and isinstance(s.value.func, ast.Name) and s.value.func.id == "field":
                rep.problems.append(f"{cname}.{name}: field(...) in the schema; use const(\"help\")/scale(\"help\") and "
                                    f"put the value in configs/base.yaml")
                continue
            else:
                kind, value_node, help_node = "const", s.value, None   # a plain default = a constant
            try:
                value = eval(compile(ast.Expression(value_node), "<schema value>", "eval"), dict(_SAFE))
            except Exception as e:  # noqa: BLE001
                rep.problems.append(f"{cname}.{name}: cannot evaluate its value {ast.get_source_segment(src, value_node)!r} "
                                    f"({e}); move it to configs/base.yaml by hand")
                continue
            try:
                help_text = "" if help_node is None else eval(
                    compile(ast.Expression(help_node), "<schema help>", "eval"), dict(_SAFE))
            except Exception as e:  # noqa: BLE001
                rep.problems.append(f"{cname}.{name}: help is not a plain string ({e})")
                continue
            good = True
            for key in keys:
                found, yv = _lookup(base, key)
                if not found:
                    rep.missing.append((key, value))
                    good = False
                    continue
                rounded: list = []
                if value in ({}, []) and yv not in ({}, []):   # an empty container only fixed the type
                    rep.placeholders.append((key, value, yv))
                elif not _equal(value, yv, rounded):
                    (rep.accepted if accept_yaml else rep.disagree).append((key, value, yv))
                    good = good and accept_yaml
                elif rounded:
                    rep.rounded.append((key, value, yv))
            if not good:
                continue
            head = s.value.col_offset + len(kind) + 1
            text = f"{kind}(" + _help_literal(str(help_text), head, head) + ")"
            edits.append((pos(s.value.lineno, s.value.col_offset), pos(s.value.end_lineno, s.value.end_col_offset), text))
            rep.converted.extend(keys)
    for start, end, text in sorted(edits, reverse=True):
        src = src[:start] + text + src[end:]
    return fill_helps(src, rep.migrated), rep


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0],
                                 epilog="Re-run after merging branches that added old-style fields; commit "
                                        "schema.py (and base.yaml if you fixed it).")
    ap.add_argument("--schema", type=Path, default=SCHEMA, help="schema.py to rewrite (default: this checkout's)")
    ap.add_argument("--base", type=Path, default=BASE, help="base.yaml holding the values (default: this checkout's)")
    ap.add_argument("--check", action="store_true", help="report only; exit 1 while any field still has a value")
    ap.add_argument("--accept-yaml", action="store_true",
                    help="rewrite fields that disagree with base.yaml too (base.yaml's value is the one that ran)")
    args = ap.parse_args(argv)
    src = args.schema.read_text()
    try:
        base = yaml.safe_load(args.base.read_text()) or {}
    except yaml.YAMLError as e:
        print(f"{args.base}: not valid YAML ({e}); fix it first", file=sys.stderr)
        return 2
    try:
        new, rep = convert(src, base, args.accept_yaml)
    except SyntaxError as e:
        print(f"{args.schema}: not valid Python ({e}); resolve merge conflicts first", file=sys.stderr)
        return 2
    for key, a, b in rep.rounded:
        print(f"equal up to float rounding: {key}: schema {a!r}, base.yaml {b!r} (base.yaml's value is used)")
    for key, a, b in rep.disagree:
        print(f"DISAGREE {key}: schema {a!r} != base.yaml {b!r} -> set the intended value in {args.base} "
              f"(it is the one that ran), then re-run (or pass --accept-yaml to keep base.yaml's)")
    for key, a, b in rep.placeholders:
        print(f"placeholder: {key}: schema {a!r} only fixed the type; base.yaml's value is kept")
    for key, a, b in rep.accepted:
        print(f"ACCEPTED base.yaml's value for {key}: {b!r} (schema had {a!r})")
    for key, a in rep.missing:
        print(f"MISSING {key}: schema has {a!r}, {args.base} lacks the key -> add `{key.rsplit('.', 1)[-1]}: "
              f"{json.dumps(a)}  # <its source>` under '{key.rsplit('.', 1)[0] if '.' in key else '<top>'}', then re-run")
    for p in rep.problems:
        print(f"PROBLEM {p}")
    for m in rep.migrated:
        print(f"migrated: {m}")
    changed = new != src
    if args.check:
        print(f"{args.schema}: {len(rep.converted)} field(s) still carry a value, {rep.new_style} in the new style"
              + ("" if rep.ok else "; see above"))
        return 0 if (not changed and rep.ok) else 1
    if changed:
        compile(new, str(args.schema), "exec")   # never write a schema that does not parse
        args.schema.write_text(new)
    print(f"{args.schema}: {len(rep.converted)} field key(s) moved to the new style, {rep.new_style} field(s) already "
          f"new" + ("" if rep.ok else f"; {len(rep.disagree)} disagree, {len(rep.missing)} missing, "
                   f"{len(rep.problems)} problem(s): fix them and re-run"))
    return 0 if rep.ok else 1


if __name__ == "__main__":
    sys.exit(main())
