"""The brain genotype: a NEAT-style CPPN that gives the CPG coupling weights (paper section F, Fig. 4).

A feed-forward network with five inputs ``(x1, y1, x2, y2, bias)`` (the grid cells of two hinges and a
constant 1) and one output with the signed sine activation, so every weight lies in [-1, 1]; hidden
nodes start as tanh. A CPPN made ``with_channel`` has a second sine output, the sensory channel:
queried with one hinge's cell twice, it gives the weight v_i with which that hinge's oscillator
receives the sensory signal (docs/cpg.md, "Sensory channel"); the paper's CPPN has none. Nodes and
links carry innovation numbers from one counter per genome (a lineage's history: the brain is never
crossed over, so no shared innovation database is needed). Mutation follows MultiNEAT's roulette: one
operator per call, drawn with the weights in ``MUTATION_WEIGHTS`` among those that apply. Every draw
comes from the ``numpy.random.Generator`` passed in (docs/genotypes.md).
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass, replace
from functools import cached_property

import numpy as np

from morphevo.errors import MorphevoError
from morphevo.limits import MAX_BRAIN_HIDDEN, MAX_BRAIN_LINKS

#: Input node ids: the first hinge's grid cell, the second's, and the bias input (always 1).
INPUTS = (0, 1, 2, 3, 4)
BIAS = 4
#: The output node's id; hidden nodes get ids from the innovation counter.
OUTPUT = 5
#: The sensory channel's output node id (a CPPN ``with_channel`` only): below the inputs, so that it
#: meets no hidden node id of any genome.
CHANNEL = -1
#: Links weigh at most this much either way (the reference's MultiNEAT MaxWeight).
MAX_WEIGHT = 8.0
#: Initial mutations applied to the fully connected start network.
INITIAL_MUTATIONS = 10
#: Standard deviation of the Gaussian added to every weight by a weight mutation (our choice).
WEIGHT_SIGMA = 0.5

#: Hidden-node activations; a new hidden node is tanh (the reference's only hidden activation).
ACTIVATIONS: dict[str, Callable[[np.ndarray], np.ndarray]] = {
    "tanh": np.tanh,
    "sine": np.sin,
    "gaussian": lambda v: np.exp(-v * v),
    "sigmoid": lambda v: 0.5 * (1.0 + np.tanh(0.5 * v)),
    "abs": np.abs,
}
HIDDEN_ACTIVATION = "tanh"

#: Relative weights of the mutation operators (docs/genotypes.md; ``activation`` is ours).
MUTATION_WEIGHTS = {
    "add_link": 0.5,
    "remove_link": 0.5,
    "add_node": 0.2,
    "remove_node": 0.2,
    "weights": 0.8,
    "activation": 0.1,
}


@dataclass(frozen=True)
class Node:
    """A hidden node: its id (an innovation number) and activation name."""

    id: int
    activation: str


@dataclass(frozen=True)
class Link:
    """A weighted link from ``source`` to ``target``, with its innovation number."""

    innovation: int
    source: int
    target: int
    weight: float


@dataclass(frozen=True)
class Cppn:
    """A feed-forward CPPN: hidden nodes, links, the next free innovation number, and whether it has the
    sensory channel's output (``with_channel``).

    Validated on construction: at most ``MAX_BRAIN_HIDDEN`` hidden nodes and ``MAX_BRAIN_LINKS`` links,
    ids unique, links between existing nodes, into hidden nodes or an output only, no duplicate or
    cyclic links, finite weights within +-8, known activations.
    """

    hidden: tuple[Node, ...]
    links: tuple[Link, ...]
    next_innovation: int
    with_channel: bool = False

    def __post_init__(self) -> None:
        if len(self.hidden) > MAX_BRAIN_HIDDEN or len(self.links) > MAX_BRAIN_LINKS:
            raise MorphevoError(
                f"brain: {len(self.hidden)} hidden nodes and {len(self.links)} links, more than the limits "
                f"of {MAX_BRAIN_HIDDEN} and {MAX_BRAIN_LINKS}"
            )
        ids = [node.id for node in self.hidden]
        if len(set(ids)) != len(ids) or any(i <= OUTPUT for i in ids):
            raise MorphevoError(f"brain: hidden node ids {ids} must be distinct and above {OUTPUT}")
        for node in self.hidden:
            if node.activation not in ACTIVATIONS:
                raise MorphevoError(
                    f"brain: node {node.id} has unknown activation {node.activation!r} "
                    f"(one of {sorted(ACTIVATIONS)})"
                )
        numbers = ids + [link.innovation for link in self.links]
        if len(set(numbers)) != len(numbers) or not all(OUTPUT < n < self.next_innovation for n in numbers):
            raise MorphevoError(
                f"brain: innovation numbers {numbers} must be distinct, above {OUTPUT} and below "
                f"next_innovation {self.next_innovation}"
            )
        if not isinstance(self.with_channel, bool):
            raise MorphevoError(f"brain: with_channel must be true or false, not {self.with_channel!r}")
        sources, targets = set(INPUTS) | set(ids), set(ids) | set(self.outputs)
        for link in self.links:
            if link.source not in sources or link.target not in targets or link.source == link.target:
                raise MorphevoError(f"brain: link {link.innovation} joins {link.source} -> {link.target}")
            if not -MAX_WEIGHT <= link.weight <= MAX_WEIGHT:
                raise MorphevoError(f"brain: link {link.innovation} weight {link.weight!r} not in [-8, 8]")
        if len({(link.source, link.target) for link in self.links}) != len(self.links):
            raise MorphevoError("brain: two links join the same pair of nodes")
        if len(self.order) != len(self.hidden):
            raise MorphevoError("brain: the links form a cycle")

    @property
    def outputs(self) -> tuple[int, ...]:
        """The output node ids: ``OUTPUT``, and ``CHANNEL`` when the CPPN has the channel."""
        return (OUTPUT, CHANNEL) if self.with_channel else (OUTPUT,)

    @cached_property
    def order(self) -> tuple[int, ...]:
        """Hidden node ids in an evaluation (topological) order; shorter than ``hidden`` on a cycle."""
        pending = {
            node.id: {link.source for link in self.links if link.target == node.id} for node in self.hidden
        }
        done: set[int] = set(INPUTS)
        order: list[int] = []
        while ready := sorted(i for i, needs in pending.items() if needs <= done):
            for i in ready:
                order.append(i)
                done.add(i)
                del pending[i]
        return tuple(order)

    def reaches(self, start: int, goal: int) -> bool:
        """True when a path of links leads from node ``start`` to node ``goal``."""
        frontier, seen = [start], {start}
        while frontier:
            node = frontier.pop()
            if node == goal:
                return True
            for link in self.links:
                if link.source == node and link.target not in seen:
                    seen.add(link.target)
                    frontier.append(link.target)
        return False


#: The brain genotype is the CPPN.
BrainGenotype = Cppn


def _query(genotype: Cppn, coords_a: np.ndarray, coords_b: np.ndarray, output: int) -> np.ndarray:
    """Output node ``output`` for each pair of grid cells, (P, 2) and (P, 2) -> (P,) in [-1, 1]: all P
    pairs at once, one vector per node; a node without links sums to 0."""
    a = np.asarray(coords_a, dtype=float).reshape(-1, 2)
    b = np.asarray(coords_b, dtype=float).reshape(-1, 2)
    if a.shape != b.shape:
        raise ValueError(f"coords_a {a.shape} and coords_b {b.shape} must have the same shape")
    values = {0: a[:, 0], 1: a[:, 1], 2: b[:, 0], 3: b[:, 1], BIAS: np.ones(len(a))}
    activation = {node.id: ACTIVATIONS[node.activation] for node in genotype.hidden}
    activation[output] = np.sin
    for node in (*genotype.order, output):
        total = np.zeros(len(a))
        for link in genotype.links:
            if link.target == node:
                total += link.weight * values[link.source]
        values[node] = activation[node](total)
    return values[output]


def query_weights(genotype: Cppn, coords_a: np.ndarray, coords_b: np.ndarray) -> np.ndarray:
    """The CPPN's coupling output for each pair of grid cells: ``coords_a``, ``coords_b`` (P, 2) -> (P,)
    in [-1, 1]."""
    return _query(genotype, coords_a, coords_b, OUTPUT)


def query_channel(genotype: Cppn, coords: np.ndarray) -> np.ndarray:
    """The sensory channel v of the hinges at grid cells ``coords`` (P, 2) -> (P,) in [-1, 1]: the
    channel output queried with each cell twice, as the coupling's diagonal is. ``MorphevoError`` for a
    CPPN without the channel."""
    if not genotype.with_channel:
        raise MorphevoError("this brain genotype has no sensory channel output")
    return _query(genotype, coords, coords, CHANNEL)


def _clip(weight: float) -> float:
    return float(np.clip(weight, -MAX_WEIGHT, MAX_WEIGHT))


def _add_link(cppn: Cppn, rng: np.random.Generator) -> Cppn:
    """A new link with a uniform weight in [-1, 1] between a uniformly chosen unlinked feed-forward pair."""
    candidates = _open_pairs(cppn)
    source, target = candidates[int(rng.integers(len(candidates)))]
    link = Link(cppn.next_innovation, source, target, float(rng.uniform(-1.0, 1.0)))
    return replace(cppn, links=(*cppn.links, link), next_innovation=cppn.next_innovation + 1)


def _open_pairs(cppn: Cppn) -> list[tuple[int, int]]:
    """Pairs (source, target) a new link may join without duplicating a link or closing a cycle."""
    linked = {(link.source, link.target) for link in cppn.links}
    hidden = [node.id for node in cppn.hidden]
    return [
        (s, t)
        for s in (*INPUTS, *hidden)
        for t in (*hidden, *cppn.outputs)
        if s != t and (s, t) not in linked and not cppn.reaches(t, s)
    ]


def _remove_link(cppn: Cppn, rng: np.random.Generator) -> Cppn:
    drop = int(rng.integers(len(cppn.links)))
    return replace(cppn, links=cppn.links[:drop] + cppn.links[drop + 1 :])


def _add_node(cppn: Cppn, rng: np.random.Generator) -> Cppn:
    """Split a uniformly chosen link a -> b into a -> new (weight 1) and new -> b (the old weight)."""
    index = int(rng.integers(len(cppn.links)))
    old = cppn.links[index]
    n = cppn.next_innovation
    links = (
        *cppn.links[:index],
        *cppn.links[index + 1 :],
        Link(n + 1, old.source, n, 1.0),
        Link(n + 2, n, old.target, old.weight),
    )
    return Cppn((*cppn.hidden, Node(n, HIDDEN_ACTIVATION)), links, n + 3, cppn.with_channel)


def _remove_node(cppn: Cppn, rng: np.random.Generator) -> Cppn:
    """Remove a uniformly chosen hidden node and its links."""
    gone = cppn.hidden[int(rng.integers(len(cppn.hidden)))].id
    hidden = tuple(node for node in cppn.hidden if node.id != gone)
    links = tuple(link for link in cppn.links if gone not in (link.source, link.target))
    return replace(cppn, hidden=hidden, links=links)


def _perturb_weights(cppn: Cppn, rng: np.random.Generator) -> Cppn:
    """Add N(0, 0.5) to every weight, clipped to +-8."""
    noise = rng.normal(0.0, WEIGHT_SIGMA, len(cppn.links))
    links = tuple(
        replace(link, weight=_clip(link.weight + d)) for link, d in zip(cppn.links, noise, strict=True)
    )
    return replace(cppn, links=links)


def _change_activation(cppn: Cppn, rng: np.random.Generator) -> Cppn:
    """Give a uniformly chosen hidden node another activation, uniformly chosen."""
    index = int(rng.integers(len(cppn.hidden)))
    node = cppn.hidden[index]
    others = [name for name in ACTIVATIONS if name != node.activation]
    changed = Node(node.id, others[int(rng.integers(len(others)))])
    return replace(cppn, hidden=(*cppn.hidden[:index], changed, *cppn.hidden[index + 1 :]))


def _room_for_node(cppn: Cppn) -> bool:
    """True when splitting a link (one more node, one more link) stays within the limits."""
    return len(cppn.hidden) < MAX_BRAIN_HIDDEN and len(cppn.links) < MAX_BRAIN_LINKS


_OPERATORS: dict[str, tuple[Callable[[Cppn], bool], Callable[[Cppn, np.random.Generator], Cppn]]] = {
    "add_link": (lambda c: len(c.links) < MAX_BRAIN_LINKS and bool(_open_pairs(c)), _add_link),
    "remove_link": (lambda c: bool(c.links), _remove_link),
    "add_node": (lambda c: bool(c.links) and _room_for_node(c), _add_node),
    "remove_node": (lambda c: bool(c.hidden), _remove_node),
    "weights": (lambda c: bool(c.links), _perturb_weights),
    "activation": (lambda c: bool(c.hidden), _change_activation),
}


def mutate_brain(genotype: Cppn, rng: np.random.Generator) -> Cppn:
    """One mutation, drawn by ``MUTATION_WEIGHTS`` among the operators that apply to ``genotype`` (none
    that would take it beyond ``MAX_BRAIN_HIDDEN`` nodes or ``MAX_BRAIN_LINKS`` links).

    Some operator always applies: a CPPN without links can add one, one with links can perturb them.
    """
    names = [name for name, (applies, _) in _OPERATORS.items() if applies(genotype)]
    weights = np.array([MUTATION_WEIGHTS[name] for name in names])
    name = names[int(rng.choice(len(names), p=weights / weights.sum()))]
    return _OPERATORS[name][1](genotype, rng)


def _input_links(outputs: tuple[int, ...], first: int, rng: np.random.Generator) -> tuple[Link, ...]:
    """Every input linked to each of ``outputs`` (output by output) with a uniform weight in [-1, 1],
    innovation numbers from ``first`` on."""
    pairs = [(i, output) for output in outputs for i in INPUTS]
    weights = rng.uniform(-1.0, 1.0, len(pairs))
    return tuple(
        Link(first + k, i, o, float(w)) for k, ((i, o), w) in enumerate(zip(pairs, weights, strict=True))
    )


def add_channel(cppn: Cppn, rng: np.random.Generator) -> Cppn:
    """``cppn`` with the sensory channel output, every input linked to it as a random genotype's are
    (new innovation numbers); the coupling output is untouched, so the CPG's weights stay the genome's.
    A CPPN that has the channel comes back as it is."""
    if cppn.with_channel:
        return cppn
    links = _input_links((CHANNEL,), cppn.next_innovation, rng)
    return Cppn(cppn.hidden, cppn.links + links, cppn.next_innovation + len(links), with_channel=True)


def random_brain_genotype(
    rng: np.random.Generator, mutations: int = INITIAL_MUTATIONS, *, with_channel: bool = False
) -> Cppn:
    """Every input linked to the output (and, ``with_channel``, then to the channel output) with a
    uniform weight in [-1, 1], then ``mutations`` mutations. Without the channel the draws are the
    paper's CPPN's, so a seed gives the genomes it always gave."""
    links = _input_links((OUTPUT, CHANNEL) if with_channel else (OUTPUT,), OUTPUT + 1, rng)
    cppn = Cppn((), links, OUTPUT + 1 + len(links), with_channel)
    for _ in range(mutations):
        cppn = mutate_brain(cppn, rng)
    return cppn
