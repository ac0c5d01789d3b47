"""The body GRN (docs/paper-notes.md section 2): parsing, development rules, any genome grows a valid body."""

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from morphevo.body.body import MAX_MODULES, Body
from morphevo.body.modules import ActiveHinge, Core, Face
from morphevo.errors import MorphevoError
from morphevo.genome.grn import (
    BRICK_TF,
    HINGE_TF,
    RANDOM_GENOME_LENGTH,
    BodyGenotype,
    Gene,
    crossover_body,
    develop_body,
    mutate_body,
    parse_genes,
    random_body_genotype,
)
from morphevo.limits import MAX_BODY_GENES

unit = st.floats(min_value=0.0, max_value=1.0, allow_nan=False)
two_decimals = st.integers(0, 100).map(lambda i: i / 100)
genomes = st.one_of(
    st.lists(unit, max_size=400),
    st.lists(two_decimals, min_size=1, max_size=400),
    st.lists(st.sampled_from([0.0, 1.0]), max_size=400),
    st.integers(500, MAX_BODY_GENES).map(lambda n: [0.5] * n),
    st.tuples(st.integers(0, 2**32 - 1), st.integers(500, MAX_BODY_GENES)).map(
        lambda seed_n: np.random.default_rng(seed_n[0]).random(seed_n[1]).tolist()
    ),
).map(lambda genes: BodyGenotype(tuple(genes)))
short_genomes = st.lists(two_decimals, max_size=120).map(lambda genes: BodyGenotype(tuple(genes)))
seeds = st.integers(0, 2**32 - 1)

#: Threshold 0, then one gene: TF1 in [0.1, 0.3] makes 0.9 of the hinge TF at FRONT.
HINGE_GENE = (0.5, 0.1, 0.3, 0.1, 0.65, 0.9, 0.1)


def _check_body(body: Body) -> None:
    assert isinstance(body, Body) and isinstance(body.core, Core)
    assert 1 <= body.num_modules <= MAX_MODULES
    assert len(set(body.cells())) == 9 + body.num_modules - 1  # the core's 3 x 3 cells, one per other
    for p in body.bricks:
        assert p.orientation[2, 2] == 1, f"{p.path}: bricks grow upright, side faces in the plane"


@settings(max_examples=60, deadline=None)
@given(genomes)
def test_any_genome_develops_into_a_valid_body(genotype):
    _check_body(develop_body(genotype))


@settings(max_examples=25, deadline=None)
@given(genomes)
def test_development_is_deterministic(genotype):
    assert develop_body(genotype) == develop_body(BodyGenotype(tuple(genotype.genes)))


@pytest.mark.parametrize("genes", [(), (0.3,), (1.0,) * 151, (0.0,) * 151, (0.9,) * 20])
def test_genomes_without_working_genes_are_a_lone_core(genes):
    # (): no threshold, no genes. 1.0 and 0.9 are never promoters. All zeros: every gene regulates
    # and makes TF1 with amount 0, so nothing is ever made.
    body = develop_body(BodyGenotype(genes))
    assert body.num_modules == 1 and body.hinges == ()


def test_parse_reads_labels_by_bins_and_skips_gene_values():
    # promoter 0.5 then [reg 0.1 -> TF1, 0.3, 0.1, product 0.65 -> TF4, amount 0.9, site 0.1 -> FRONT]
    # (values below 0.8 inside it are not promoters); 0.85 is none; promoter 0.2 and a second gene;
    # the trailing 0.3 has only 5 values after it, so it starts no gene.
    genes = (0.0, *HINGE_GENE, 0.85, 0.2, 0.9, 0.999, 0.4, 0.6, 0.25, 0.75, 0.3, 0.1, 0.1, 0.1, 0.1, 0.1)
    parsed = parse_genes(BodyGenotype(genes))
    assert parsed == [
        Gene(regulator=0, low=0.1, high=0.3, product=HINGE_TF, amount=0.9, site=0),
        Gene(regulator=4, low=0.4, high=0.999, product=3, amount=0.25, site=3),
    ]
    assert parse_genes(BodyGenotype((0.0, 0.2, 0.1, 0.1, 0.1, 0.1, 0.1))) == []


def test_bin_edges_fall_into_the_upper_bin():
    genes = (0.0, 0.1, 0.2, 0.0, 0.0, 0.4, 0.0, 0.5, 0.1, 0.6, 0.0, 0.0, 0.8, 0.0, 0.75)
    parsed = parse_genes(BodyGenotype(genes))
    assert [(g.regulator, g.product, g.site) for g in parsed] == [(1, BRICK_TF, 2), (3, 4, 3)]


def test_a_hinge_gene_grows_hinges_from_the_core_front_and_threshold_stops_it():
    body = develop_body(BodyGenotype((0.0, *HINGE_GENE)))
    assert body.num_modules > 2
    assert isinstance(body.core.children[Face.FRONT], ActiveHinge)
    assert all(isinstance(p.module, ActiveHinge) and p.module.rotation == 0 for p in body.placements[1:])
    front = [p for p in body.placements if p.path.startswith("core/front")]
    assert [p.cell for p in front] == [(2 + k, 0) for k in range(len(front))]  # a straight chain
    # With threshold 1.0 the hinge TF (0.9 made once, then decaying) never exceeds it.
    assert develop_body(BodyGenotype((1.0, *HINGE_GENE))).num_modules == 1


def test_rotation_tf_above_half_rotates_the_hinge():
    rotation_gene = (0.5, 0.1, 0.3, 0.1, 0.9, 0.9, 0.1)  # the same regulation, 0.9 of TF5 at FRONT
    body = develop_body(BodyGenotype((0.0, *HINGE_GENE, *rotation_gene)))
    first = body.core.children[Face.FRONT]
    assert isinstance(first, ActiveHinge) and first.rotation == 90
    assert (
        body.placements[1].bends_in_plane
        != develop_body(BodyGenotype((0.0, *HINGE_GENE))).placements[1].bends_in_plane
    )


def test_body_genotype_rejects_values_outside_the_unit_interval():
    for bad in (-0.01, 1.01, float("nan"), float("inf")):
        with pytest.raises(MorphevoError, match="body gene 1"):
            BodyGenotype((0.5, bad))


def test_random_genome_has_151_two_decimal_values_and_a_hinge():
    rng = np.random.default_rng(7)
    for _ in range(5):
        genotype = random_body_genotype(rng)
        assert len(genotype.genes) == RANDOM_GENOME_LENGTH
        assert all(round(g, 2) == g for g in genotype.genes)
        assert develop_body(genotype).hinges


def test_plain_random_draw_is_uniform_values_and_resampling_draws_again():
    plain = random_body_genotype(np.random.default_rng(3), tries=1)
    expected = tuple(round(v, 2) for v in np.random.default_rng(3).random(RANDOM_GENOME_LENGTH).tolist())
    assert plain.genes == expected
    rng = np.random.default_rng(3)
    draws = [random_body_genotype(rng, tries=1) for _ in range(100)]
    first_with_hinge = next(d for d in draws if develop_body(d).hinges)
    assert random_body_genotype(np.random.default_rng(3)) == first_with_hinge


@settings(max_examples=80, deadline=None)
@given(genomes, seeds)
def test_mutation_gives_a_valid_genome_one_edit_away(genotype, seed):
    child = mutate_body(genotype, np.random.default_rng(seed))
    assert isinstance(child, BodyGenotype)
    assert all(0.0 <= g <= 1.0 for g in child.genes)
    assert abs(len(child.genes) - len(genotype.genes)) <= 1
    if len(child.genes) == len(genotype.genes):  # perturb or swap: at most two positions differ
        assert sum(a != b for a, b in zip(child.genes, genotype.genes, strict=True)) <= 2
    assert child == mutate_body(genotype, np.random.default_rng(seed))
    _check_body(develop_body(child))


def _gene_ends(genes: tuple[float, ...]) -> list[int]:
    """Lengths k at which ``genes[1:][:k]`` ends a gene; [0] for a genome without genes."""
    values = genes[1:]
    counts = [len(parse_genes(BodyGenotype((0.0, *values[:k])))) for k in range(len(values) + 1)]
    return [k for k in range(1, len(counts)) if counts[k] > counts[k - 1]] or [0]


@settings(max_examples=60, deadline=None)
@given(short_genomes, short_genomes, seeds)
def test_crossover_joins_a_gene_prefix_of_each_parent(parent1, parent2, seed):
    child = crossover_body(parent1, parent2, np.random.default_rng(seed))
    thresholds = [p.genes[0] for p in (parent1, parent2) if p.genes]
    if not thresholds:
        assert child.genes == ()
        return
    assert child.genes[0] == pytest.approx(np.mean(thresholds))
    rest = child.genes[1:]
    splits = [
        (k1, k2)
        for k1 in _gene_ends(parent1.genes)
        for k2 in _gene_ends(parent2.genes)
        if rest == parent1.genes[1 : 1 + k1] + parent2.genes[1 : 1 + k2]
    ]
    assert splits, "the child is parent 1's genes up to a gene's end, then parent 2's"
    assert child == crossover_body(parent1, parent2, np.random.default_rng(seed))
    _check_body(develop_body(child))


def test_a_genome_longer_than_the_bound_is_refused():
    BodyGenotype((0.5,) * MAX_BODY_GENES)
    with pytest.raises(MorphevoError, match=f"1,?001 values, more than the limit of {MAX_BODY_GENES}"):
        BodyGenotype((0.5,) * (MAX_BODY_GENES + 1))


@given(seeds)
def test_mutation_at_the_bound_never_grows_the_genome(seed):
    rng = np.random.default_rng(seed)
    full = BodyGenotype(tuple(round(v, 2) for v in rng.random(MAX_BODY_GENES).tolist()))
    for _ in range(20):
        assert len(mutate_body(full, rng).genes) <= MAX_BODY_GENES


@settings(max_examples=20, deadline=None)
@given(seeds)
def test_crossover_of_long_parents_stays_within_the_bound_and_keeps_whole_genes(seed):
    rng = np.random.default_rng(seed)
    parents = [BodyGenotype(tuple(np.round(rng.random(n), 2).tolist())) for n in (MAX_BODY_GENES, 900)]
    child = crossover_body(*parents, rng)
    assert len(child.genes) <= MAX_BODY_GENES
    rest = child.genes[1:]
    assert any(rest[:k] == parents[0].genes[1 : 1 + k] for k in _gene_ends(parents[0].genes))


def test_evolution_by_mutation_and_crossover_alone_stays_bounded():
    """The unbounded growth once seen (8,881 values): 3,000 rounds of crossover then mutation between
    members of a small population, always keeping the longest, never leave the bound."""
    rng = np.random.default_rng(5)
    population = [random_body_genotype(rng, tries=1) for _ in range(4)]
    longest = 0
    for _ in range(3000):
        first, second = sorted(population, key=lambda g: -len(g.genes))[:2]
        child = mutate_body(crossover_body(first, second, rng), rng)
        population[int(rng.integers(len(population)))] = child
        longest = max(longest, len(child.genes))
    assert MAX_BODY_GENES - 50 < longest <= MAX_BODY_GENES
