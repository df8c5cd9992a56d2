from __future__ import annotations

import json

import pytest

from pipeline.text.annotations import parse_tokens
from pipeline.text.labels import (
    Verb,
    lemma_candidates,
    load_verb_rules,
    object_phrase,
    rule_label,
    rule_verb,
    simple_sentence,
    third_person,
    verbs,
)
from schemas.annotate import ACTION_LABELS, check_labels


def test_paper_vocabulary_and_rule_table_agree():
    assert len(ACTION_LABELS) == len(set(ACTION_LABELS))
    rules = load_verb_rules()
    assert set(rules.values()) <= set(ACTION_LABELS)
    assert set(rules.values()) == set(ACTION_LABELS)  # every label has at least one verb


@pytest.mark.parametrize(("text", "label"), [
    ("A person carries the box.", "Carry"),
    ("A person is sitting on a stool.", "Sit"),
    ("Someone picked up the cup.", "Lift"),
    ("A person kicks the ball with his right foot.", "Kick"),
    ("A person sips from the bottle.", "Drink"),
    ("A person turns the chair around.", "Rotate"),
    ("A person is dragging the suitcase.", "Move"),
    ("A person holds the racket with his right hand.", "Hold"),
    ("A person passes the ball.", "Pass"),
    ("A person squats holding the kettlebell.", "Exercise"),
    ("A person carefully studies the object.", None),
])
def test_rule_on_untagged_text(text, label):
    assert rule_label(text) == label


def test_a_noun_after_a_determiner_is_not_a_verb():
    # 'hand' is a Pass verb, but here a noun after 'his right'.
    assert rule_label("A person stands with a box in his right hand.") is None


def test_tagged_text_uses_verb_tokens_only():
    tokens = parse_tokens("a/DET person/NOUN use/VERB both/DET hand/NOUN to/PART lift/VERB a/DET box/NOUN")
    verb, label = rule_verb("A person uses both hands to lift a box.", tokens)
    assert (verb, label) == (Verb("lift"), "Lift")
    assert [v.lemma for v in verbs("", tokens)] == ["use", "lift"]


def test_particle_kept_for_the_simplified_sentence():
    tokens = parse_tokens("a/DET person/NOUN sit/VERB on/ADP a/DET stool/NOUN")
    verb, _ = rule_verb("A person sits on a stool.", tokens)
    assert simple_sentence(verb, "stool") == "A person sits on the stool."
    assert simple_sentence(Verb("carry"), None) == "A person carries the object."


def test_labels_param_restricts_the_rule():
    assert rule_label("A person kicks the ball.", labels=("Hold", "Move")) is None
    assert rule_label("A person kicks the ball.", labels=("kick",)) == "kick"  # spelt as given


def test_rule_table_from_a_file(tmp_path):
    path = tmp_path / "rules.json"
    path.write_text(json.dumps({"_note": "x", "Hold": ["grab"], "Move": ["grab"]}))
    with pytest.raises(ValueError, match="'grab' maps to both"):
        load_verb_rules(path)


@pytest.mark.parametrize(("word", "lemma"), [("sitting", "sit"), ("carried", "carry"), ("pushes", "push"),
                                               ("lifts", "lift"), ("raising", "raise"), ("grabbed", "grab")])
def test_lemma_candidates(word, lemma):
    assert lemma in lemma_candidates(word)


@pytest.mark.parametrize(("lemma", "form"), [("carry", "carries"), ("push", "pushes"), ("sit", "sits"),
                                               ("play", "plays"), ("pass", "passes"), ("have", "has")])
def test_third_person(lemma, form):
    assert third_person(lemma) == form


@pytest.mark.parametrize("bad", [[], ["Hold", "hold"], ["Hold", " "]])
def test_check_labels_rejects(bad):
    with pytest.raises(ValueError, match="labels"):
        check_labels(bad)


@pytest.mark.parametrize("text, label", [
    ("A person picks up the mug, lifts it to the mouth and drinks from it.", "Drink"),
    ("A person walks to the chair, turns around and sits down on it.", "Sit"),
    ("A person lifts the box with both hands and carries it forward.", "Carry"),
    ("A person lifts the box, holds it and puts it back down.", "Lift"),  # only preparatory verbs: the first
    ("A person turns the box around.", "Rotate"),  # 'turn' with an object is the action itself
])
def test_preparatory_verbs_give_way_to_the_main_one(text, label):
    assert rule_label(text) == label


def test_plain_first_verb_rule_without_preparatory_verbs():
    text = "A person picks up the mug and drinks from it."
    assert rule_verb(text, preparatory=frozenset())[1] == "Lift"


@pytest.mark.parametrize("code, words", [
    ("boxlarge", "large box"), ("largebox", "large box"), ("chairwood", "wooden chair"), ("soccer_ball", "soccer ball"),
    ("SoccerBall", "soccer ball"), ("backpack", "backpack"), ("17", "object"), (None, "object"),
])
def test_object_codes_in_words(code, words):
    assert object_phrase(code) == words


def test_simple_sentence_names_the_object_in_words():
    verb, _ = rule_verb("A person lifts the large box.")
    assert simple_sentence(verb, "boxlarge") == "A person lifts the large box."


def test_two_particles_kept_for_the_simplified_sentence():
    verb, label = rule_verb("A person turns around and sits down on the chair.")
    assert (verb, label) == (Verb("sit", "down on"), "Sit")
    assert simple_sentence(verb, "chairwood") == "A person sits down on the wooden chair."
