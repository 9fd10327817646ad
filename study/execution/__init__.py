"""The second stage: a planned run executed. The run loop (:mod:`.engine`) drives an optimiser or a grid
(:mod:`.drivers`) through the cached evaluator (:mod:`.evaluation`, :mod:`.store`), which sends chunks of designs
to the workers (:mod:`.parallel`, evaluating with :mod:`.vectorised`); observers (:mod:`.observers`) write what
each step recorded, the Pareto archive (:mod:`.archive`) keeps the front. Imports :mod:`study.campaign` and
:mod:`study.common`, never the report."""
