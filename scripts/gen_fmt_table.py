#!/usr/bin/env python3
# The table fmt_binades of api/api_fmt.c (paste its output there):
# per binade of float32 (exponent field E = 1..254): e0 = dec_exp of its smallest value,
# mthr = the smallest significand m (2^23..2^24) with dec_exp(m 2^q) = e0 + 1 (2^24: none),
# and for e = e0, e0+1 the multiplier T = 2^(q+32) 10^(8-e) as Tm 2^-r, Tm in [2^63, 2^64).
from fractions import Fraction
import math
p10 = {k: float('1e%d' % k) for k in range(-80, 81)}
def dec_exp(a):  # as api_fmt.c's dec_exp on the double a
    e2 = math.frexp(a)[1] - 1
    e = (e2 * 1233) >> 12
    if e + 1 <= 80 and a >= p10[e + 1]: e += 1
    return e
rows = []
for E in range(1, 255):
    q = E - 150
    e0 = dec_exp(math.ldexp(1 << 23, q))
    mthr = 1 << 24
    lo, hi = 1 << 23, (1 << 24) - 1
    if dec_exp(math.ldexp(hi, q)) != e0:
        assert dec_exp(math.ldexp(hi, q)) == e0 + 1
        while lo < hi:
            mid = (lo + hi) // 2
            if dec_exp(math.ldexp(mid, q)) == e0: lo = mid + 1
            else: hi = mid
        mthr = lo
    ent = [e0, mthr]
    for e in (e0, e0 + 1):
        T = Fraction(2) ** (q + 32) * Fraction(10) ** (8 - e)
        fl = math.floor(math.log2(T))
        if Fraction(2) ** fl > T: fl -= 1
        if Fraction(2) ** (fl + 1) <= T: fl += 1
        r = 63 - fl
        Tm = math.floor(T * Fraction(2) ** r)
        assert (1 << 63) <= Tm < (1 << 64), (E, e)
        assert 0 < r < 64
        ent += [Tm, r]
    rows.append(ent)
print("/* made by scripts/gen_fmt_table.py */")
print("static const fmt_binade fmt_binades[254] = {")
for E, (e0, mthr, T0, r0, T1, r1) in zip(range(1, 255), rows):
    print("    {{0x%016xu, 0x%016xu}, 0x%06x, %d, {%d, %d}}, /* E = %d */" % (T0, T1, mthr, e0, r0, r1, E))
print("};")
