# Convenience wrappers; the scripts need nothing but Python and bash.
.PHONY: reproduce test demo bench clean
reproduce:
	bash scripts/reproduce
test:
	bash scripts/test
demo:
	bash scripts/setup-env && .venv/bin/uamcts demo
bench:
	bash scripts/setup-env && .venv/bin/uamcts bench
clean:
	rm -rf .venv .pytest_cache .mypy_cache .ruff_cache .hypothesis
