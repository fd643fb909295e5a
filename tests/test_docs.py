"""The user's documents: the README stays a short user's page, and every relative link of the README, the
docs and the results' pages leads to a file that exists."""
import re
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
PAGES = [ROOT / "README.md", ROOT / "results" / "README.md", *sorted((ROOT / "docs").glob("*.md"))]


def test_the_readme_is_a_short_page_with_the_two_commands():
    text = (ROOT / "README.md").read_text(encoding="utf-8")
    assert len(text.splitlines()) <= 220
    blocks = re.findall(r"^```bash\n(.*?)\n```", text, flags=re.M | re.S)
    assert "scripts/run_task.py hang_tire" in blocks[0] and "pytest" in blocks[1]  # .ci/run runs the second


def test_every_relative_link_resolves():
    broken = []
    for page in PAGES:
        for target in re.findall(r"\]\(([^)#\s]+)(?:#[^)]*)?\)", page.read_text(encoding="utf-8")):
            if "://" in target or target.startswith("mailto:"):
                continue
            if not (page.parent / target).exists():
                broken.append(f"{page.relative_to(ROOT)}: {target}")
    assert broken == []
