"""Ctrl-C halfway through `generate`, then `--resume`: python benchmarks/interrupt_resume.py [PROMPTS] [N] [SECONDS]
Runs `python -m ergoshort generate ce` on the first N prompts (default 2,000 of data/rplan/test.jsonl),
sends SIGINT after SECONDS (default 50), checks that every line written is valid JSON, resumes, and
compares the result with an uninterrupted run. Prints JSON."""
import json
import signal
import subprocess
import sys
import tempfile
import time
from pathlib import Path

src = sys.argv[1] if len(sys.argv) > 1 else "data/rplan/test.jsonl"
n = int(sys.argv[2]) if len(sys.argv) > 2 else 2000
wait = float(sys.argv[3]) if len(sys.argv) > 3 else 50
tmp = Path(tempfile.mkdtemp())
prompts = tmp / "prompts.jsonl"
prompts.write_text("".join(open(src).readlines()[:n]))
out, ref = tmp / "gen.jsonl", tmp / "ref.jsonl"
cmd = [sys.executable, "-m", "ergoshort", "generate", "ce", "--prompts", str(prompts)]
p = subprocess.Popen(cmd + ["--out", str(out)], stderr=subprocess.PIPE, text=True)
time.sleep(wait)
p.send_signal(signal.SIGINT)
err = p.communicate()[1]
lines = out.read_text().splitlines()
valid = all(isinstance(json.loads(line), dict) for line in lines)
t = time.perf_counter()
subprocess.run(cmd + ["--out", str(out), "--resume"], capture_output=True, check=True)
resume_s = time.perf_counter() - t
subprocess.run(cmd + ["--out", str(ref)], capture_output=True, check=True)
print(json.dumps({"prompts": n, "exit_code": p.returncode, "lines_after_interrupt": len(lines), "all_valid_json": valid,
                  "message": err.strip().splitlines()[-2] if err.strip() else "", "resume_seconds": round(resume_s, 1),
                  "equal_to_uninterrupted": sorted(out.read_text().splitlines()) == sorted(ref.read_text().splitlines())}))
