"""The shared pieces every experiment uses: atomic files and manifests (provenance), moving
averages and t-intervals (stats), the algorithm half of the presets (presets) and the check of a
reproduction against the committed results (reproduced). Imports nothing else from experiments/."""
