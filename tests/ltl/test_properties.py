"""Hypothesis properties: print∘parse round trip, stutter invariance of LTL\\X on lassos,
and agreement of simplification and negation with the semantics."""

from hypothesis import given, settings
from hypothesis import strategies as st

from barrierplan.ltl import (
    FALSE,
    TRUE,
    And,
    Equiv,
    Finally,
    Globally,
    Implies,
    Not,
    Or,
    Prop,
    Release,
    StrongRelease,
    Until,
    WeakUntil,
    Xor,
    accepts_lasso,
    evaluate,
    negate,
    parse,
    simplify,
    to_string,
    translate,
)

NAMES = ["a", "b", "c"]
ODD_NAMES = ["Foo", "F1", "x y", "true", "U", "G", 'q"uote', "back\\slash", "_z9", "aUb", "xor"]

atoms = st.one_of(
    st.sampled_from([Prop(n) for n in NAMES]),
    st.sampled_from([TRUE, FALSE]),
)
odd_atoms = st.one_of(atoms, st.sampled_from([Prop(n) for n in ODD_NAMES]))


def _formulas(leaves):
    def extend(children):
        return st.one_of(
            st.builds(Not, children),
            st.builds(Finally, children),
            st.builds(Globally, children),
            st.builds(lambda xs: And(tuple(xs)), st.lists(children, min_size=2, max_size=3)),
            st.builds(lambda xs: Or(tuple(xs)), st.lists(children, min_size=2, max_size=3)),
            *(
                st.builds(op, children, children)
                for op in (Implies, Equiv, Xor, Until, WeakUntil, Release, StrongRelease)
            ),
        )

    return st.recursive(leaves, extend, max_leaves=8)


formulas = _formulas(atoms)
letters = st.frozensets(st.sampled_from(NAMES), max_size=3)
lassos = st.tuples(st.lists(letters, max_size=3), st.lists(letters, min_size=1, max_size=3))


@given(_formulas(odd_atoms))
@settings(max_examples=300, deadline=None)
def test_print_parse_round_trip(f):
    assert parse(to_string(f)) == f


@given(formulas, lassos, st.data())
@settings(max_examples=200, deadline=None)
def test_stutter_invariance(f, lasso, data):
    prefix, loop = lasso
    word = list(prefix) + list(loop)
    # repeat one letter (in the prefix or in the loop) a few more times
    i = data.draw(st.integers(0, len(word) - 1))
    times = data.draw(st.integers(1, 3))
    if i < len(prefix):
        p2, l2 = prefix[: i + 1] + [prefix[i]] * times + prefix[i + 1 :], loop
    else:
        j = i - len(prefix)
        p2, l2 = prefix, loop[: j + 1] + [loop[j]] * times + loop[j + 1 :]
    verdict = evaluate(f, prefix, loop)
    assert evaluate(f, p2, l2) == verdict
    assert accepts_lasso(translate(f), p2, l2) == verdict


@given(formulas, lassos)
@settings(max_examples=200, deadline=None)
def test_simplify_and_negate_preserve_meaning(f, lasso):
    prefix, loop = lasso
    v = evaluate(f, prefix, loop)
    assert evaluate(simplify(f), prefix, loop) == v
    assert evaluate(negate(f), prefix, loop) == (not v)
