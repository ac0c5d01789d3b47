"""Bodies grown from 1000 random genomes: module count, hinge count, lone cores (docs/genotypes.md).

Compares the reference's plain draw (151 uniform values, ``tries=1``) with our initialisation, which
draws again until the body has a hinge. Run: ``python benchmarks/genome_stats.py [--n 1000] [--seed 0]``.
"""

from __future__ import annotations

import argparse
import time

import numpy as np

from morphevo.genome.grn import INIT_TRIES, develop_body, random_body_genotype


def distribution(n: int, seed: int, tries: int) -> tuple[np.ndarray, np.ndarray, float, float]:
    """Module and hinge counts of ``n`` random bodies; mean seconds per random genome and per development."""
    rng = np.random.default_rng(seed)
    start = time.perf_counter()
    genotypes = [random_body_genotype(rng, tries=tries) for _ in range(n)]
    drawn = time.perf_counter()
    bodies = [develop_body(genotype) for genotype in genotypes]
    developed = time.perf_counter()
    modules = np.array([b.num_modules for b in bodies])
    hinges = np.array([len(b.hinges) for b in bodies])
    return modules, hinges, (drawn - start) / n, (developed - drawn) / n


def describe(name: str, values: np.ndarray) -> str:
    q = np.percentile(values, [10, 25, 50, 75, 90])
    quantiles = " ".join(f"{v:g}" for v in q)
    return f"  {name:8s} mean {values.mean():5.2f}  p10/25/50/75/90 {quantiles}  max {values.max()}"


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--n", type=int, default=1000, help="random genomes (default 1000)")
    parser.add_argument("--seed", type=int, default=0, help="seed (default 0)")
    args = parser.parse_args()
    for label, tries in (("plain draw (reference)", 1), (f"our init (up to {INIT_TRIES} draws)", INIT_TRIES)):
        modules, hinges, draw, develop = distribution(args.n, args.seed, tries)
        print(
            f"{label}: {args.n} genomes, seed {args.seed}; "
            f"{1000 * draw:.1f} ms per draw, {1000 * develop:.1f} ms per development"
        )
        print(describe("modules", modules))
        print(describe("hinges", hinges))
        print(
            f"  lone core {np.mean(modules == 1):6.1%}   no hinge {np.mean(hinges == 0):6.1%}   "
            f"30 modules (limit) {np.mean(modules == 30):6.1%}"
        )
        counts = np.bincount(modules, minlength=31)[1:]
        print("  modules histogram 1..30: " + " ".join(str(c) for c in counts))
        print("  hinges histogram 0..29:  " + " ".join(str(c) for c in np.bincount(hinges, minlength=30)))


if __name__ == "__main__":
    main()
