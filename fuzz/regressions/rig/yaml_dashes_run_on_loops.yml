%YAML:1.0
----widt4
i: -48
K1: