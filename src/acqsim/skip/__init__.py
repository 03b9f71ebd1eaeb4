"""The skip bounds: the radius beyond which a detector stretch cannot reach the threshold
except with a stated probability (:mod:`acqsim.skip.radius`), and its candidate bounds
(:mod:`acqsim.skip.bounds`: Markov, concentration, Chernoff; :mod:`acqsim.skip.moments`:
:mod:`acqsim.skip.intervals`: interval sums)."""
