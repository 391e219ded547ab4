"""English and Norwegian Bokmål are complete, and nothing a farmer reads escapes translation.

- every string in locale/nb (server and JavaScript) is translated and none is fuzzy;
- the committed .mo files say what the .po files say (they are compiled from them);
- every string marked in the code is in the .po files (a fresh makemessages finds no new one);
- no template or page script shows words that are not marked for translation (as far as
  a pattern can tell: text between tags, and the attributes a person reads).
"""

import re
import shutil
from pathlib import Path

import polib
import pytest
from django.core.management import call_command
from django.test import override_settings

ROOT = Path(__file__).resolve().parents[1]
LOCALE = ROOT / "locale" / "nb" / "LC_MESSAGES"
DOMAINS = ["django", "djangojs"]
SOURCES = ["fleet", "vehicles", "tasks", "templates", "static"]
# Words that read the same in both languages: names of formats and units.
SAME_IN_BOTH = {
    "GeoJSON, GPX, KML / KMZ",
    "— km/h",
    "GPX",
    "KML",
    "GeoJSON",
    "CSV",
    "ISOXML",
    "kWh",
}
READ_ATTRIBUTES = ("aria-label", "title", "placeholder", "alt")


def catalog(domain: str) -> polib.POFile:
    return polib.pofile(str(LOCALE / f"{domain}.po"))


@pytest.mark.parametrize("domain", DOMAINS)
def test_every_norwegian_string_is_translated_and_none_is_fuzzy(domain):
    po = catalog(domain)
    assert not po.untranslated_entries(), [e.msgid for e in po.untranslated_entries()]
    assert not po.fuzzy_entries(), [e.msgid for e in po.fuzzy_entries()]
    assert len(po) > 100


@pytest.mark.parametrize("domain", DOMAINS)
def test_the_compiled_catalogue_says_what_the_po_file_says(domain):
    po = catalog(domain)
    mo = polib.mofile(str(LOCALE / f"{domain}.mo"))
    compiled = {(e.msgid, e.msgstr, tuple(sorted(e.msgstr_plural.items()))) for e in mo}
    written = {(e.msgid, e.msgstr, tuple(sorted(e.msgstr_plural.items()))) for e in po}
    assert written <= compiled, "compile the .mo again: " + str(sorted(written - compiled)[:5])


def test_every_marked_string_is_in_the_catalogue(tmp_path, monkeypatch):
    if shutil.which("xgettext") is None:
        pytest.fail("makemessages needs GNU gettext's xgettext (Debian: apt-get install gettext)")
    for name in SOURCES:
        shutil.copytree(ROOT / name, tmp_path / name, ignore=shutil.ignore_patterns("__pycache__"))
    (tmp_path / "locale").mkdir()
    monkeypatch.chdir(tmp_path)
    with override_settings(LOCALE_PATHS=[tmp_path / "locale"]):
        for domain in DOMAINS:
            call_command("makemessages", locale=["nb"], domain=domain, verbosity=0)
    for domain in DOMAINS:
        fresh = tmp_path / "locale" / "nb" / "LC_MESSAGES" / f"{domain}.po"
        found = {e.msgid for e in polib.pofile(str(fresh))}
        known = {e.msgid for e in catalog(domain)}
        new = sorted(found - known)
        assert not new, f"new strings for {domain}.po (makemessages -l nb, then translate): {new}"


def _unmarked_template_text(path: Path) -> list[str]:
    text = path.read_text()
    # What is marked, or comes from elsewhere, becomes a placeholder; then any words left
    # between tags or in an attribute a person reads were written into the template.
    text = re.sub(r"{% blocktranslate.*?{% endblocktranslate %}", "§", text, flags=re.S)
    text = re.sub(r"{% block body_class %}.*?{% endblock %}", "", text)
    text = re.sub(r"{{.*?}}|{%\s*translate .*?%}", "§", text, flags=re.S)
    text = re.sub(r"{%.*?%}|{#.*?#}", "", text, flags=re.S)
    text = re.sub(r"<(style|script)\b.*?</\1>", " ", text, flags=re.S)
    problems = []
    for attribute in READ_ATTRIBUTES:
        for value in re.findall(rf'\s{attribute}="([^"]*)"', text):
            if re.search(r"[A-Za-z]{2}", value):
                problems.append(f'{attribute}="{value}"')
    for words in re.sub(r"<[^>]*>", "\n", text).splitlines():
        words = words.replace("§", "").strip()
        if re.search(r"[A-Za-z]{2}", words) and words not in SAME_IN_BOTH:
            problems.append(words)
    return problems


def test_no_template_shows_words_that_are_not_marked():
    problems = {
        str(path.relative_to(ROOT)): found
        for path in sorted((ROOT / "templates").rglob("*.html"))
        if (found := _unmarked_template_text(path))
    }
    assert not problems


# In a page script: words between tags of an HTML string, or a plain string put on the page.
JS_TEXT = [
    re.compile(r">\s*([A-Z][a-z]+(?: [a-z]+)*[.…]?)\s*<"),
    re.compile(r"""(?:textContent|title|placeholder)\s*=\s*["'`]([A-Za-z][^"'`$]*)["'`]"""),
    re.compile(r"""(?:toast|result|say)\(\s*["'`]([A-Za-z][^"'`$]*)["'`]"""),
]


def test_no_page_script_shows_words_that_are_not_marked():
    problems = {}
    for path in sorted((ROOT / "static" / "js").glob("*.js")):
        found = [m for pattern in JS_TEXT for m in pattern.findall(path.read_text())]
        if found:
            problems[path.name] = found
    assert not problems
