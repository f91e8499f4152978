"""Scripts for developers, not shipped in the package: `figures/` measure and print the figures
the docs cite, `checks/` check or regenerate what the suite holds. Each runs from the
repository root as a module, `python -m tools.figures.NAME` / `python -m tools.checks.NAME`
(`--help` for its flags), against the vkparallax of that checkout; the README's "Tools" lists
them all. Every timing loop goes through vkparallax.bench.harness."""
