# Convenience wrappers; the scripts need nothing but Python and bash.
.PHONY: reproduce test demo clean
reproduce:
	bash scripts/reproduce
test:
	bash scripts/test
demo:
	bash scripts/setup-env && .venv/bin/uamcts demo
clean:
	rm -rf .venv .pytest_cache .mypy_cache .ruff_cache .hypothesis
