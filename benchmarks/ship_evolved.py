"""Write the evolved-like genomes shipped with morphevo (``src/morphevo/job/evolved.json``): what the job's
estimate times and ``bench_paper.py`` measures as evolved bodies.

From the final populations of every experiment in the stores ``--db``: round robin over the
repetitions (of every store), fittest first, one individual at a time, each of a phenotype
(``phenotype_key``) not taken yet, until ``--count``. The file records, per genome, the experiment,
the individual's id, its fitness and its number of hinges, and in ``source`` the command given here
(with ``--source``: how the stores were made).

Run: ``python benchmarks/ship_evolved.py --db STORE ... --count 8 --source TEXT --out
src/morphevo/job/evolved.json``.
"""

from __future__ import annotations

import argparse
import json
from pathlib import Path

import mujoco

from morphevo.evolve.evaluation import phenotype_key
from morphevo.evolve.settings import EvolutionSettings
from morphevo.genome.genome import develop
from morphevo.genome.serialize import genome_from_dict
from morphevo.store.db import experiments, final_individuals, open_store


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--db", nargs="+", required=True)
    parser.add_argument("--count", type=int, default=8)
    parser.add_argument("--source", required=True, help="how the stores were made")
    parser.add_argument("--out", type=Path, required=True)
    args = parser.parse_args()

    queues = []
    for db in args.db:
        store = open_store(db, create=False)
        try:
            with store.session() as session:
                for e in experiments(session):
                    dynamics = EvolutionSettings.from_dict(e.settings).dynamics
                    by_repetition: dict[int, list] = {}
                    for i in final_individuals(session, e.id):
                        by_repetition.setdefault(i.repetition_id, []).append(
                            (e.name, i.id, i.fitness, i.genome)
                        )
                    for members in by_repetition.values():
                        queues.append((dynamics, sorted(members, key=lambda m: (-m[2], m[1]))))
        finally:
            store.close()
    taken: set[str | None] = set()
    shipped = []
    while len(shipped) < args.count and any(members for _, members in queues):
        for dynamics, members in queues:
            while members and len(shipped) < args.count:
                name, individual, fitness, genome = members.pop(0)
                key = phenotype_key(genome, "paper", 30.0, dynamics)
                if key is None or key in taken:
                    continue
                taken.add(key)
                hinges = len(develop(genome_from_dict(genome), dynamics)[0].hinges)
                shipped.append(
                    {
                        "experiment": name,
                        "individual": individual,
                        "fitness": round(fitness, 4),
                        "hinges": hinges,
                        "genome": genome,
                    }
                )
                break
    source = (
        f"{args.source}; then python benchmarks/ship_evolved.py --db {' '.join(args.db)} "
        f"--count {args.count} "
        f"(MuJoCo {mujoco.__version__}): the fittest distinct phenotypes of the final populations, round "
        "robin over the repetitions"
    )
    lines = ",\n".join(f"  {json.dumps(entry)}" for entry in shipped)  # one genome a line
    text = f'{{\n "source": {json.dumps(source)},\n "genomes": [\n{lines}\n ]\n}}\n'
    args.out.write_text(text, encoding="utf-8")
    print(f"{args.out}: {len(shipped)} genomes, hinges {[g['hinges'] for g in shipped]}")


if __name__ == "__main__":
    main()
