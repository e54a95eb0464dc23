import re
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]


def test_ci_runs_the_readme_test_command():
    readme = (ROOT / "README.md").read_text()
    blocks = re.findall(r"```bash\n(.*?)\n```", readme, flags=re.S)
    test_cmd = next(b for b in blocks if "pytest" in b and "[test]" in b).strip()
    assert test_cmd in (ROOT / ".ci" / "run").read_text()


def test_torch_requirement_admits_the_local_cpu_build():
    text = (ROOT / "pyproject.toml").read_text()
    spec = re.search(r'"torch([^"]*)"', text).group(1)
    from packaging.specifiers import SpecifierSet

    assert "2.13.0" in SpecifierSet(spec)
    assert "2.14.0" not in SpecifierSet(spec)  # a newer one would pull a CUDA build
