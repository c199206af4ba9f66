"""ARB register allocation: scalars into components of as few TEMP registers as possible.

Linear scan over the schedule. A component is free for an instruction at time T when no scalar
placed there is still read after T (an instruction may overwrite what it reads). Scalars of
one instruction share a register (one write mask); scalars that a later operand reads together
are steered into one register when it has room, and where they did not end up together the
operand is gathered just before its instruction by MOVs into free components. Single results
(DP3, RSQ) take the highest free component and vectors the lowest, so scalars pack into the
.w of registers holding vec3s.
"""
from __future__ import annotations

import itertools
from typing import Iterable

from .arb_select import FIXED, VECTOR, Atom, Instr, Ref


class Allocation:
    def __init__(self):
        self.where: dict[int, tuple[int, int]] = {}  # atom id -> (register, component)
        self.registers = 0
        self.instrs: list[Instr] = []


def _group_key(ref: Ref, where) -> tuple:
    if ref.kind == "t":
        return ("t", where[ref.key.id][0], ref.neg)
    if ref.kind == "r":  # one element register through A0.x
        return ("r", ref.key[1], ref.key[2], ref.neg)
    if ref.kind == "i" and ref.key[0].attr[0] != "uniform":
        return ("i", id(ref.key[0]), ref.neg)
    return ("p",)  # uniforms and constants: resolved together into one PARAM later


def allocate(instrs: list[Instr]) -> Allocation:
    times = {id(ins): 2 * t for t, ins in enumerate(instrs)}
    last: dict[int, int] = {}
    partners: dict[int, list[tuple[int, list[int]]]] = {}  # atom -> [(time, atoms read with it)]
    for ins in instrs:
        t = times[id(ins)]
        for s in ins.srcs:
            atoms = [r.key.id for r in s if r is not None and r.kind == "t"]
            for a in atoms:
                last[a] = max(last.get(a, -1), t)
                partners.setdefault(a, []).append((t, atoms))
    alloc = Allocation()
    occupant: list[list[int | None]] = []  # register -> component -> atom id

    def free(reg: int, comp: int, when: int) -> bool:
        a = occupant[reg][comp]
        return a is None or last.get(a, -1) <= when

    def new_register() -> int:
        occupant.append([None] * 4)
        return len(occupant) - 1

    def pick(reg: int, count: int, when: int, fixed: list[int] | None, prefer: list[int | None]) -> list[int] | None:
        if fixed is not None:
            return fixed if all(free(reg, c, when) for c in fixed) else None
        open_ = [c for c in range(4) if free(reg, c, when)]
        if len(open_) < count:
            return None
        chosen: list[int | None] = [None] * count
        for j, p in enumerate(prefer):
            if p is not None and p in open_ and p not in chosen:
                chosen[j] = p
        rest = [c for c in (open_[::-1] if count == 1 else open_) if c not in chosen]
        for j in range(count):
            if chosen[j] is None:
                chosen[j] = rest.pop(0)
        if count > 1 and any(chosen[j] is None for j in range(count)):
            return None
        return chosen  # type: ignore[return-value]

    def place(atoms: list[Atom], when: int, fixed: list[int] | None, candidates: Iterable[int],
              prefer_of) -> None:
        seen: set[int] = set()
        for reg in itertools.chain(candidates, range(len(occupant))):
            if reg in seen:
                continue
            seen.add(reg)
            comps = pick(reg, len(atoms), when, fixed, prefer_of(reg))
            if comps is not None:
                break
        else:
            reg = new_register()
            comps = pick(reg, len(atoms), when, fixed, prefer_of(reg))
        for a, c in zip(atoms, comps):
            occupant[reg][c] = a.id
            alloc.where[a.id] = (reg, c)

    for ins in instrs:
        t = times[id(ins)]
        # gather operands whose scalars are not in one register
        for k, s in enumerate(ins.srcs):
            live = [r for r in s if r is not None]
            groups: dict[tuple, list[Ref]] = {}
            for r in live:
                groups.setdefault(_group_key(r, alloc.where), []).append(r)
            if len(groups) <= 1:
                continue
            ins.srcs[k] = _gather(s, groups, t - 1, alloc, occupant, free, new_register, last)
        alloc.instrs.append(ins)
        # place what it writes
        if ins.out is not None:
            continue
        atoms = [a for a in ins.dests if a is not None]
        fixed = [j for j, a in enumerate(ins.dests) if a is not None] if ins.shape == FIXED else None
        want: dict[int, int] = {}
        for a in atoms:
            for when, group in partners.get(a.id, []):
                for b in group:
                    if b in alloc.where:
                        reg = alloc.where[b][0]
                        want[reg] = want.get(reg, 0) + 1
        dying = []
        for s in ins.srcs:
            for r in s:
                if r is not None and r.kind == "t" and last.get(r.key.id) == t:
                    dying.append(alloc.where[r.key.id][0])
        mine = {a.id for a in atoms}
        pending = {b for a in atoms for _w, group in partners.get(a.id, []) for b in group
                   if b not in alloc.where and b not in mine}
        if want:
            candidates: Iterable[int] = sorted(want, key=lambda r: -want[r]) + dying
        elif pending:
            # scalars read later together with ones not yet written: leave room for them. The
            # registers with that room are looked for lazily, in order: placing stops at the first
            # that takes the scalars, so scanning every register for every instruction (quadratic
            # in the registers a program needs) bought nothing
            need = len(atoms) + len(pending)
            roomy = (r for r in range(len(occupant)) if sum(1 for c in range(4) if free(r, c, t)) >= need)
            first = next(roomy, None)
            if first is None:
                candidates = [new_register()] if need <= 4 else dying
            else:
                candidates = itertools.chain([first], roomy, dying)
        else:
            candidates = dying

        def prefer_of(reg, ins=ins):
            if ins.shape != VECTOR:
                return [None] * len(atoms)
            out = []
            spread = [s for s in ins.srcs if len(set(s)) == len(s) > 1]  # a broadcast scalar says nothing
            for j in range(len(atoms)):
                c = None
                for s in spread:
                    r = s[j]
                    if r is not None and r.kind == "t" and alloc.where[r.key.id][0] == reg:
                        c = alloc.where[r.key.id][1]
                        break
                out.append(c)
            return out

        place(atoms, t, fixed, candidates, prefer_of)
    alloc.registers = len(occupant)
    return alloc


def _gather(operand, groups, when, alloc, occupant, free, new_register, last) -> list:
    """MOV the scalars of an operand into one register just before its instruction (at `when`)."""
    distinct = {}
    for r in operand:
        if r is not None:
            distinct.setdefault(r, None)
    temp_groups = sorted((key for key in groups if key[0] == "t"), key=lambda key: -len(groups[key]))
    target, keep = None, None
    for key in temp_groups:
        reg = key[1]
        outside = [r for r in distinct if _group_key(r, alloc.where) != key]
        if key[2] and outside:
            # ARB negates a whole operand: a negated group kept in place cannot share it with
            # the gathered scalars, which the MOVs hold with their own signs
            continue
        if sum(1 for c in range(4) if free(reg, c, when)) >= len(outside):
            target, keep = reg, key
            break
    if target is None:
        for reg in range(len(occupant)):
            if sum(1 for c in range(4) if free(reg, c, when)) >= len(distinct):
                target = reg
                break
        else:
            target = new_register()
    replaced: dict[Ref, Ref] = {}
    for key, refs in groups.items():
        if key == keep:
            continue
        uniq = list(dict.fromkeys(refs))
        atoms = [Atom(None) for _ in uniq]
        comps = [c for c in range(4) if free(target, c, when)][:len(uniq)]
        for a, c in zip(atoms, comps):
            occupant[target][c] = a.id
            alloc.where[a.id] = (target, c)
            last[a.id] = when + 1
        alloc.instrs.append(Instr("MOV", VECTOR, atoms, [uniq], name="gather"))
        for r, a in zip(uniq, atoms):
            replaced[r] = Ref("t", a)
    return [replaced.get(r, r) if r is not None else None for r in operand]
