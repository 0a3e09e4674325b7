"""The HTML report of a spec's designs (``synth report``)."""
