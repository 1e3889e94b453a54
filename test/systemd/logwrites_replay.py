#!/usr/bin/env python3
"""Replays a dm-log-writes log of the state directory's file system to every
crash state worth checking and loads the state file in each, as compassd
would after a power cut there.

dm-log-writes (drivers/md/dm-log-writes.c) logs each write to the data
device once it has COMPLETED, and a flush once it has completed too, so a
prefix of the log is a state the disk could have been in when the power
went. Log format (little endian): sector 0 the super block {u64 magic
0x6a736677736872, u64 version 1, u64 nr_entries, u32 sectorsize}; then per
entry one sector {u64 sector, u64 nr_sectors, u64 flags, u64 data_len}
(+ the mark's text for a MARK entry) followed by nr_sectors sectors of the
written data (none for a DISCARD). Flags: FLUSH 1, FUA 2, DISCARD 4,
MARK 8, METADATA 16. sector / nr_sectors count in sectorsize units.

Crash states checked (from the "ready" mark on, when the state directory
holds a complete file):
  * every flush/FUA entry (what the file system promised durable there);
  * --between states per interval between two such marks, at random
    entries (seeded): writes after the last flush partly there, partly
    dropped — the cases a missing fsync or a wrong write order would show.
Each state: the image replayed to that entry, copied, its ext4 journal
recovered with `e2fsck -E journal_only` (no mount: a mount would replay the
journal into the only copy), the directory listed and calibration.state
dumped with debugfs, then every dumped file loaded with state_check
(LoadCalibrationState, the daemon's code).

Verdict per state: restored (a complete save: its save_sequence), torn
(quarantined: the daemon would set it aside as *.bad), missing. Failures:
any torn file, a missing file (the old file must stay until the rename), a
save_sequence lower than in an earlier state (a save undone), and a final
state that is not the last save. Prints the number of crash states checked
and exits 1 on any failure.

  logwrites_replay.py --log LOG.img --data-size BYTES --state-check BIN
                      [--between 1] [--seed 1] [--work DIR] [--expect-last N]
"""

import argparse
import os
import random
import shutil
import struct
import subprocess
import sys
import time

MAGIC = 0x6a736677736872
FLUSH, FUA, DISCARD, MARK = 1, 2, 4, 8


def read_log(path):
    """[(index, sector, nr_sectors, flags, mark, data_offset)] and sectorsize."""
    with open(path, "rb") as f:
        magic, version, nr_entries, sectorsize = struct.unpack("<QQQI", f.read(28))
        if magic != MAGIC:
            raise SystemExit(f"{path}: not a dm-log-writes log (magic {magic:#x})")
        if version != 1:
            raise SystemExit(f"{path}: log version {version}, this replayer reads 1")
        entries = []
        pos = sectorsize  # the first entry follows the super block's sector
        for i in range(nr_entries):
            f.seek(pos)
            head = f.read(sectorsize)
            if len(head) < 32:
                raise SystemExit(f"{path}: entry {i} of {nr_entries} past the end")
            sector, nr, flags, data_len = struct.unpack("<QQQQ", head[:32])
            mark = head[32:32 + data_len].decode("utf-8", "replace") if flags & MARK else ""
            data = pos + sectorsize
            entries.append((i, sector, nr, flags, mark, data))
            pos = data + (0 if flags & DISCARD else nr * sectorsize)
    return entries, sectorsize


def apply(log, image, entry, sectorsize):
    _, sector, nr, flags, _, data = entry
    if nr == 0:
        return
    if flags & DISCARD:
        image.seek(sector * sectorsize)
        image.write(b"\0" * (nr * sectorsize))
        return
    log.seek(data)
    image.seek(sector * sectorsize)
    image.write(log.read(nr * sectorsize))


def recover_and_dump(image, scratch, out_file):
    """Copies the replayed image, recovers its journal there, dumps the
    state file; returns the directory listing (names)."""
    subprocess.run(["cp", "--sparse=always", image, scratch], check=True)
    # journal_only: replay the journal, nothing else; exit 0/1 = fine.
    r = subprocess.run(["e2fsck", "-E", "journal_only", "-p", scratch],
                       capture_output=True, text=True)
    if r.returncode not in (0, 1):
        return None, f"e2fsck -E journal_only exit {r.returncode}: {r.stdout}{r.stderr}".strip()
    ls = subprocess.run(["debugfs", "-R", "ls /", scratch], capture_output=True, text=True)
    names = ls.stdout.split()
    if os.path.exists(out_file):
        os.unlink(out_file)
    if "calibration.state" in names:
        subprocess.run(["debugfs", "-R", f"dump /calibration.state {out_file}", scratch],
                       capture_output=True, check=True)
    return names, ""


def main():
    ap = argparse.ArgumentParser(description=__doc__,
                                 formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--log", required=True, help="the log device's image")
    ap.add_argument("--data-size", type=int, required=True, help="the data device's size, bytes")
    ap.add_argument("--state-check", required=True, help="the state_check binary")
    ap.add_argument("--between", type=int, default=1,
                    help="random states per interval between two flush/FUA marks")
    ap.add_argument("--seed", type=int, default=1)
    ap.add_argument("--work", default=None, help="scratch dir (default: beside the log)")
    ap.add_argument("--expect-last", type=int, default=None,
                    help="the save_sequence the final state must hold")
    args = ap.parse_args()
    t0 = time.time()
    entries, sectorsize = read_log(args.log)
    marks = {e[4]: e[0] for e in entries if e[3] & MARK}
    if "ready" not in marks:
        raise SystemExit(f"{args.log}: no 'ready' mark (marks: {sorted(marks)})")
    ready = marks["ready"]
    end = marks.get("end", len(entries) - 1)
    flush_points = [e[0] for e in entries if ready <= e[0] <= end and e[3] & (FLUSH | FUA)]
    rng = random.Random(args.seed)
    checks = set(flush_points) | {ready, end}
    bounds = [ready] + flush_points + [end]
    for a, b in zip(bounds, bounds[1:]):
        inner = list(range(a + 1, b))
        for k in rng.sample(inner, min(args.between, len(inner))):
            checks.add(k)
    checks = sorted(checks)
    n_writes = sum(1 for e in entries if e[2] and not e[3] & DISCARD)
    print(f"logwrites: {len(entries)} entries ({n_writes} writes, {len(flush_points)} flush/FUA "
          f"marks between 'ready' #{ready} and 'end' #{end}), sector size {sectorsize}; "
          f"checking {len(checks)} crash states", flush=True)

    work = args.work or os.path.join(os.path.dirname(os.path.abspath(args.log)), "replay")
    shutil.rmtree(work, ignore_errors=True)
    os.makedirs(os.path.join(work, "states"))
    image_path = os.path.join(work, "image")
    scratch = os.path.join(work, "scratch")
    with open(image_path, "wb") as f:
        f.truncate(args.data_size)
    dumped = {}    # entry index -> (dump path or None, names, error)
    with open(args.log, "rb") as log, open(image_path, "r+b") as image:
        todo = iter(checks)
        nxt = next(todo, None)
        for e in entries:
            if nxt is None:
                break
            apply(log, image, e, sectorsize)
            if e[0] == nxt:
                image.flush()
                out = os.path.join(work, "states", f"{e[0]:07d}.state")
                names, err = recover_and_dump(image_path, scratch, out)
                dumped[e[0]] = (out if os.path.exists(out) else None, names, err)
                nxt = next(todo, None)
    # Load every dumped file the daemon's way, in one process.
    files = [d[0] for d in dumped.values() if d[0]]
    verdicts = {}
    for chunk in range(0, len(files), 200):
        r = subprocess.run([args.state_check] + files[chunk:chunk + 200],
                           capture_output=True, text=True, check=True)
        for line in r.stdout.splitlines():
            path, _, rest = line.partition(" ")
            verdicts[path] = rest
    counts = {"restored": 0, "torn": 0, "missing": 0, "error": 0}
    failures = []
    last_seq, seqs = -1, set()
    for idx in checks:
        out, names, err = dumped[idx]
        kind = "flush" if idx in flush_points else "between"
        if err:
            counts["error"] += 1
            failures.append(f"#{idx} ({kind}): {err}")
            continue
        if out is None:
            counts["missing"] += 1
            failures.append(f"#{idx} ({kind}): no calibration.state (directory: {names})")
            continue
        v = verdicts.get(out, "no verdict")
        if v.startswith("restored"):
            counts["restored"] += 1
            seq = int(v.split()[1])
            seqs.add(seq)
            if seq < last_seq:
                failures.append(f"#{idx} ({kind}): save {seq} after save {last_seq} (a save undone)")
            last_seq = max(last_seq, seq)
        else:
            counts["torn"] += 1
            failures.append(f"#{idx} ({kind}): {v}")
    final = verdicts.get(dumped[checks[-1]][0] or "", "")
    if args.expect_last is not None and not final.startswith(f"restored {args.expect_last} "):
        failures.append(f"final state: '{final}', expected save {args.expect_last}")
    print(f"logwrites: {len(checks)} crash states checked ({len(flush_points)} at flush/FUA, "
          f"{len(checks) - len(flush_points)} between) in {time.time() - t0:.1f} s: "
          f"{counts['restored']} restored a complete save ({len(seqs)} distinct saves, "
          f"{min(seqs) if seqs else '-'}..{max(seqs) if seqs else '-'}), "
          f"{counts['torn']} torn/mixed, {counts['missing']} missing, {counts['error']} errors")
    for f in failures[:20]:
        print(f"logwrites: FAIL {f}")
    print("logwrites: " + ("PASS" if not failures else f"FAIL ({len(failures)} states)"))
    return 0 if not failures else 1


if __name__ == "__main__":
    sys.exit(main())
