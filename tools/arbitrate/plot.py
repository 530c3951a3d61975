#!/usr/bin/env python3
"""Plot `primo arbitrate --csv` files: one panel per file, the command (as a step between 0
and 1 for the behaviour named), its filtered value and its weight over time.

    python3 tools/arbitrate/plot.py OUT.svg BEHAVIOUR LABEL=RUN.csv ...

Pure Python, for BENCHMARKS.md.
"""
import csv
import sys


def main():
    out, name, runs = sys.argv[1], sys.argv[2], sys.argv[3:]
    w, h, pad = 760, 170, 40
    parts = [f'<svg xmlns="http://www.w3.org/2000/svg" width="{w}" height="{h * len(runs) + 20}"'
             f' font-family="sans-serif" font-size="12"><rect width="100%" height="100%" fill="white"/>']
    for i, run in enumerate(runs):
        label, path = run.split("=", 1)
        rows = list(csv.DictReader(open(path)))
        t = [float(r["time_secs"]) for r in rows]
        series = [
            ("command", [1.0 if r["command"] == name else 0.0 for r in rows], "#bbbbbb"),
            ("filtered command", [float(r[f"filtered_{name}"]) for r in rows], "#3060c0"),
            ("weight", [float(r[f"weight_{name}"]) for r in rows], "#c03030"),
        ]
        top = i * h + 20
        x = lambda v: pad + (w - 2 * pad) * v / t[-1]
        y = lambda v: top + (h - 40) * (1.0 - v)
        parts.append(f'<text x="{pad}" y="{top - 4}">{label}: {name}</text>')
        parts.append(f'<line x1="{pad}" y1="{y(0)}" x2="{w - pad}" y2="{y(0)}" stroke="black"/>')
        for v in (0.0, 0.5, 1.0):
            parts.append(f'<text x="4" y="{y(v) + 4}">{v:.1f}</text>')
        for s in range(int(t[-1]) + 1):
            parts.append(f'<text x="{x(s) - 4}" y="{y(0) + 14}">{s}</text>')
        for k, (title, vals, colour) in enumerate(series):
            pts = " ".join(f"{x(a):.1f},{y(b):.1f}" for a, b in zip(t, vals))
            parts.append(f'<polyline points="{pts}" fill="none" stroke="{colour}" stroke-width="1.5"/>')
            parts.append(f'<text x="{w - pad - 330 + 110 * k}" y="{top + 10}" fill="{colour}">{title}</text>')
    parts.append(f'<text x="{w / 2 - 30}" y="{h * len(runs) + 16}">time, s</text></svg>')
    open(out, "w").write("\n".join(parts))


if __name__ == "__main__":
    main()
