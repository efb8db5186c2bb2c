"""The story of a generated world (``random_cast``): Gargamel's wish, the women (one full
solution and decoys), the colours of the rings and the wells, and the posters."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from robot_api.messages import COLOURS, HAIR_COLOURS, HAIR_LENGTHS
from sim.world import N_FACES

WOMAN_NAMES = ("ana", "berta", "cilka", "dora", "eva", "fani", "greta", "hana", "iva", "jana", "katja", "lea",
               "maja", "nina", "olga", "petra", "rozi", "sara", "tina", "urska", "vesna", "zala")


@dataclass
class Cast:
    """The story of a world before placement (``women``: name, hair, favourite colour, will marry)."""

    prefers: tuple[str, str]
    approves: tuple[str, ...] | None
    women: list  # (name, hair, favourite_colour, will_marry)
    ring_colours: list
    well_colours: list
    poster_images: list


def _other_hair(rng, prefers):
    options = [(a, b) for a in HAIR_LENGTHS for b in HAIR_COLOURS if (a, b) != prefers]
    return options[int(rng.integers(len(options)))]


def random_cast(rng: np.random.Generator, *, max_wells: int | None = None) -> Cast:
    """Gargamel's wish, the women (one full solution and decoys), the colours of rings and wells,
    and the posters. ``max_wells``: at most this many wells (at least 1; a small map has room for
    few), drawn the same way otherwise."""
    prefers = (str(rng.choice(HAIR_LENGTHS)), str(rng.choice(HAIR_COLOURS)))
    n_women = int(rng.integers(4, 7))
    n_rings = int(rng.integers(4, 9))
    n_wells = int(rng.integers(3, 7))
    if max_wells is not None:
        n_wells = max(1, min(n_wells, int(max_wells)))
    n_posters = int(rng.integers(1, 4))
    sol = str(rng.choice(COLOURS))
    others = [c for c in COLOURS if c != sol]
    decoy_kinds = ["mismatch", "refuses", "no_ring", "no_well", "unapproved", "mismatch", "refuses"]
    kinds = ["solution"] + [str(rng.choice(decoy_kinds)) for _ in range(n_women - 1)]
    # at most one colour without rings and one without wells, so that there are colours to spare
    no_ring = str(rng.choice(others)) if "no_ring" in kinds else None
    no_well = None
    if "no_well" in kinds:
        choices = [c for c in others if c != no_ring]
        no_well = str(rng.choice(choices))
    names = [str(n) for n in rng.choice(WOMAN_NAMES, size=n_women, replace=False)]
    women = []
    for name, kind in zip(names, kinds):
        hair, fav, willing = prefers, sol, True
        if kind == "mismatch":
            hair, fav, willing = _other_hair(rng, prefers), str(rng.choice(COLOURS)), bool(rng.random() < 0.7)
        elif kind == "refuses":
            fav, willing = str(rng.choice(COLOURS)), False
        elif kind == "no_ring":
            fav, willing = no_ring, bool(rng.random() < 0.8)
        elif kind == "no_well":
            fav, willing = no_well, bool(rng.random() < 0.8)
        elif kind == "unapproved":
            fav = str(rng.choice(COLOURS))
        women.append((name, hair, fav, willing, kind))
    approves = None
    if "unapproved" in kinds or rng.random() < 0.25:
        approves = tuple(w[0] for w in women if w[1] == prefers and w[4] != "unapproved")
    # colours of rings and wells: the solution's colour exactly once each, no ring of no_ring,
    # no well of no_well; distinct colours first, repeats only when more are needed
    def colours(n, banned):
        pool = [c for c in others if c != banned]
        pool = [pool[i] for i in rng.permutation(len(pool))]
        out = [sol] + pool[: n - 1]
        while len(out) < n:
            out.append(pool[int(rng.integers(len(pool)))])
        return [out[i] for i in rng.permutation(len(out))]

    ring_colours = colours(n_rings, no_ring)
    well_colours = colours(n_wells, no_well)
    nonfaces = [int(i) for i in rng.choice(N_FACES, size=n_posters, replace=False)]
    posters = []
    for i in range(n_posters):
        if rng.random() < 0.5:
            # a flat ring picture, in a colour that matters when possible
            c = str(rng.choice([sol, no_ring or sol, str(rng.choice(COLOURS))]))
            posters.append(f"ring:{c}")
        else:
            posters.append(f"nonface:{nonfaces[i]}")
    order = rng.permutation(n_women)
    women = [women[i] for i in order]
    return Cast(prefers, approves, [w[:4] for w in women], ring_colours, well_colours, posters)
