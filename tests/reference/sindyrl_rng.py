"""common/core/random.hpp in Python: splitmix64 seeding, xoshiro256** stream, 53-bit uniforms,
Box-Muller normals. The fixtures draw from it, so they do not depend on NumPy's generators, and
the unit tests check the C++ Rng against its first values."""

import math

MASK = (1 << 64) - 1


def _rotl(x, k):
    return ((x << k) | (x >> (64 - k))) & MASK


class Rng:
    def __init__(self, seed=0):
        self.seed(seed)

    def seed(self, seed):
        z = seed & MASK
        self.s = []
        for _ in range(4):
            z = (z + 0x9E3779B97F4A7C15) & MASK
            r = z
            r = ((r ^ (r >> 30)) * 0xBF58476D1CE4E5B9) & MASK
            r = ((r ^ (r >> 27)) * 0x94D049BB133111EB) & MASK
            self.s.append(r ^ (r >> 31))
        self.spare = None

    def next_u64(self):
        s = self.s
        result = (_rotl((s[1] * 5) & MASK, 7) * 9) & MASK
        t = (s[1] << 17) & MASK
        s[2] ^= s[0]
        s[3] ^= s[1]
        s[1] ^= s[2]
        s[0] ^= s[3]
        s[2] ^= t
        s[3] = _rotl(s[3], 45)
        return result

    def uniform(self, lo=0.0, hi=1.0):
        u = (self.next_u64() >> 11) * 2.0**-53
        return u if (lo, hi) == (0.0, 1.0) else lo + (hi - lo) * u

    def normal(self, mean=0.0, stddev=1.0):
        if self.spare is not None:
            value, self.spare = self.spare, None
            return mean + stddev * value
        u1 = self.uniform()
        while u1 <= 0.0:
            u1 = self.uniform()
        u2 = self.uniform()
        r = math.sqrt(-2.0 * math.log(u1))
        a = 2.0 * math.pi * u2
        self.spare = r * math.sin(a)
        return mean + stddev * (r * math.cos(a))
