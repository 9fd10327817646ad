"""The first stage: a campaign file parsed and checked (:mod:`.parse`), its design variables and base
configuration (:mod:`.design`), its scenarios (:mod:`.scenarios`), the scheduler it may name (:mod:`.cluster`),
and the plan of a run or a batch made before anything is written (:mod:`.plan`). Imports only :mod:`study.common`
and the model."""
