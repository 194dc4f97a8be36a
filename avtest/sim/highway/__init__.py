"""highway-env (gymnasium, headless): the environments (:mod:`.env`), policies as systems under
test (:mod:`.policy`) and one grounding module per case (``lane_change``, ``left_turn``)."""
