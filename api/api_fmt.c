/* Fast decimal text of floats and doubles for the big arrays (signals, spectra).
 *
 * Float: the float's rounding interval (halfway to each neighbour) is computed exactly in
 * double, then scaled by a power of ten so the value has nine digits before the point. A
 * float's interval is then at least 6 units wide, so it always holds an integer; among the
 * integers inside it (with a 1e-15 relative safety margin against the scaling's rounding)
 * we take the one with the most trailing zeros, nearest to the value. Any decimal strictly
 * inside the interval reads back (strtof, round-to-nearest) as the same float, so the text
 * round-trips, with the fewest digits in that grid (at most 9).
 * Double: 15 significant digits, rounded, trailing zeros dropped (not a round-trip format:
 * it is for times and frequencies, which are short decimals).
 * Layout as %g would choose: fixed for decimal exponents -5..8 (-5..14 for doubles), else
 * d.ddde[-]XX. No locale, no allocation, no global state.
 * Speed (issue 15: it is most of the write phase's CPU): for normal floats the value and its
 * interval are scaled in 64-bit fixed point (one 24 x 64-bit product by a per-binade
 * multiplier, a table made by scripts/gen_fmt_table.py), decided without data-dependent
 * branches (k <= 2 digits stripped by two tests, the candidates picked by masks), the nine
 * digits from one fixed-point product kept in registers and stored at computed offsets. It
 * takes the double path's decisions exactly, asking it wherever they could differ (an end of
 * the interval or a tie within a margin); bench/write_bench checks the texts byte for byte
 * against the former formatter (bench/fmt_old.h) on all 2^32 floats (--exhaustive). */
#include "api.h"
#include <math.h>
#include <stdint.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#define P10_MIN (-80)
#define P10_MAX 80
/* 10^k for k in [-80, 80] at index k + 80; the compiler rounds each literal correctly. */
static const double p10_tab[] = {
    1e-80, 1e-79, 1e-78, 1e-77, 1e-76, 1e-75, 1e-74, 1e-73, 1e-72, 1e-71, 1e-70, 1e-69, 1e-68,
    1e-67, 1e-66, 1e-65, 1e-64, 1e-63, 1e-62, 1e-61, 1e-60, 1e-59, 1e-58, 1e-57, 1e-56, 1e-55,
    1e-54, 1e-53, 1e-52, 1e-51, 1e-50, 1e-49, 1e-48, 1e-47, 1e-46, 1e-45, 1e-44, 1e-43, 1e-42,
    1e-41, 1e-40, 1e-39, 1e-38, 1e-37, 1e-36, 1e-35, 1e-34, 1e-33, 1e-32, 1e-31, 1e-30, 1e-29,
    1e-28, 1e-27, 1e-26, 1e-25, 1e-24, 1e-23, 1e-22, 1e-21, 1e-20, 1e-19, 1e-18, 1e-17, 1e-16,
    1e-15, 1e-14, 1e-13, 1e-12, 1e-11, 1e-10, 1e-9,  1e-8,  1e-7,  1e-6,  1e-5,  1e-4,  1e-3,
    1e-2,  1e-1,  1e0,   1e1,   1e2,   1e3,   1e4,   1e5,   1e6,   1e7,   1e8,   1e9,   1e10,
    1e11,  1e12,  1e13,  1e14,  1e15,  1e16,  1e17,  1e18,  1e19,  1e20,  1e21,  1e22,  1e23,
    1e24,  1e25,  1e26,  1e27,  1e28,  1e29,  1e30,  1e31,  1e32,  1e33,  1e34,  1e35,  1e36,
    1e37,  1e38,  1e39,  1e40,  1e41,  1e42,  1e43,  1e44,  1e45,  1e46,  1e47,  1e48,  1e49,
    1e50,  1e51,  1e52,  1e53,  1e54,  1e55,  1e56,  1e57,  1e58,  1e59,  1e60,  1e61,  1e62,
    1e63,  1e64,  1e65,  1e66,  1e67,  1e68,  1e69,  1e70,  1e71,  1e72,  1e73,  1e74,  1e75,
    1e76,  1e77,  1e78,  1e79,  1e80,
};

static inline double p10(int k) {
    return p10_tab[k + 80];
}

/* floor and ceil for 0 <= x < 2^63 by truncation: no libm call (baseline x86-64 has no
 * roundsd). */
static inline double floor_pos(double x) {
    return (double)(int64_t)x;
}
static inline double ceil_pos(double x) {
    double t = (double)(int64_t)x;
    return t < x ? t + 1 : t;
}

static const int64_t p10u[10] = {1,      10,      100,      1000,      10000,
                                 100000, 1000000, 10000000, 100000000, 1000000000};

static const char digits2[201] =
    "00010203040506070809101112131415161718192021222324252627282930313233343536373839"
    "40414243444546474849505152535455565758596061626364656667686970717273747576777879"
    "8081828384858687888990919293949596979899";

/* Decimal exponent of a > 0 (finite, normal double): floor(log10(a)). */
static inline int dec_exp(double a) {
    uint64_t bits;
    memcpy(&bits, &a, sizeof bits);
    int e2 = (int)((bits >> 52) & 0x7ff) - 1023;
    int e = (e2 * 1233) >> 12; /* floor(e2 * log10(2)), possibly one low */
    if (e + 1 <= P10_MAX && a >= p10(e + 1)) e++;
    return e;
}

static inline int ndigits(uint64_t D) {
    int nd = 1;
    while (D >= 10000)
        D /= 10000, nd += 4;
    while (D >= 10)
        D /= 10, nd++;
    return nd;
}

/* Writes sign, the nd digits of D (no trailing zeros) whose first digit has decimal exponent
 * E. Copies in fixed 16-byte blocks (inlined moves, no memcpy calls), so it may scribble up to
 * API_FMT_BUF bytes past buf; the text ends at the returned length. */
static int layout(char *buf, int neg, uint64_t D, int nd, int E, int fixed_max) {
    char dg[64]; /* digits at [16, 16+nd); 16-byte copies may read up to dg + 16 + 15 + 16 */
    char *q = dg + 16, *p = q + nd; /* digits right-aligned to end at q + nd */
    while (D >= 100) {
        unsigned r = (unsigned)(D % 100);
        D /= 100;
        p -= 2;
        memcpy(p, digits2 + 2 * r, 2);
    }
    if (D >= 10)
        memcpy(p - 2, digits2 + 2 * D, 2);
    else
        p[-1] = (char)('0' + D);
    char *o = buf;
    *o = '-';
    o += neg;
    if (E >= -5 && E <= fixed_max) {
        if (E < 0) {
            memcpy(o, "0.00000000000000", 16);
            o += 1 - E;
            memcpy(o, q, 16);
            if (nd > 16) memcpy(o + 16, q + 16, 8);
            o += nd;
        } else if (nd <= E + 1) {
            memcpy(o, q, 16);
            memcpy(o + nd, "0000000000000000", 16);
            o += E + 1;
        } else {
            memcpy(o, q, 16);
            o += E + 1;
            *o++ = '.';
            memcpy(o, q + E + 1, 16);
            o += nd - E - 1;
        }
    } else {
        o[0] = q[0];
        if (nd > 1) {
            o[1] = '.';
            memcpy(o + 2, q + 1, 16);
            o += nd + 1;
        } else {
            o += 1;
        }
        *o++ = 'e';
        int x = E;
        if (x < 0) {
            *o++ = '-';
            x = -x;
        }
        if (x >= 100) {
            *o++ = (char)('0' + x / 100);
            x %= 100;
            memcpy(o, digits2 + 2 * x, 2);
            o += 2;
        } else if (x >= 10) {
            memcpy(o, digits2 + 2 * x, 2);
            o += 2;
        } else {
            *o++ = (char)('0' + x);
        }
    }
    *o = '\0';
    return (int)(o - buf);
}

static inline void store8(char *p, uint64_t v) {
    memcpy(p, &v, 8);
}

/* The text of a float's nd significant digits (1..9), given as c9 < 10^9: those digits
 * followed by 9 - nd zeros (so c9 >= 10^8), the first digit of decimal exponent E; what
 * layout() writes for them with fixed_max 8. Written for latency: the first digit and the
 * other eight (an 8-byte word, two digits per multiply and table load, from c9 / 10^8 as a
 * 7.57 fixed-point number: the multiplier 2^57 / 10^8 rounded up is exact for every c9 <
 * 10^9, checked exhaustively) stay in registers and go out as stores at computed offsets,
 * never written and read back (a 16-byte load of narrower stores stalls), with no branch on
 * the digits beyond the layout's form. May scribble up to API_FMT_BUF bytes past buf. */
static inline __attribute__((always_inline)) int layout9(char *buf, int neg, uint32_t c9, int nd,
                                                         int E) {
    const uint64_t M57 = (1ull << 57) - 1;
    uint64_t t = (uint64_t)c9 * 1441151881u;
    const char d0 = (char)('0' + (t >> 57));
    uint16_t pr[4];
    t = (t & M57) * 100;
    memcpy(&pr[0], digits2 + 2 * (t >> 57), 2);
    t = (t & M57) * 100;
    memcpy(&pr[1], digits2 + 2 * (t >> 57), 2);
    t = (t & M57) * 100;
    memcpy(&pr[2], digits2 + 2 * (t >> 57), 2);
    t = (t & M57) * 100;
    memcpy(&pr[3], digits2 + 2 * (t >> 57), 2);
    const uint64_t w = (uint64_t)pr[0] | (uint64_t)pr[1] << 16 | (uint64_t)pr[2] << 32 |
                       (uint64_t)pr[3] << 48; /* digits 2..9, the second in the low byte */
    char *o = buf;
    *o = '-';
    o += neg;
    if (E < -5 || E > 8) { /* d[.ddd]e[-]X */
        o[0] = d0;
        o[1] = '.';
        store8(o + 2, w);
        o += nd > 1 ? nd + 1 : 1;
        *o++ = 'e';
        const unsigned x = (unsigned)(E < 0 ? -E : E); /* 6..45 */
        *o = '-';
        o += E < 0;
        memcpy(o, digits2 + 2 * x + (x < 10), 2);
        o += 1 + (x >= 10);
    } else if (E < 0) {                   /* 0.000ddd */
        store8(o, 0x3030303030302e30ull); /* "0.000000" */
        o += 1 - E;
        o[0] = d0;
        store8(o + 1, w);
        o += nd;
    } else { /* the nine digits, the point inserted after P = E + 1 of them unless the
              * digits end before it (a whole number: the zeros are c9's) */
        const int P = E + 1;
        o[0] = d0;
        store8(o + 1, w);
        if (nd > P) { /* P <= 8 */
            o[P] = '.';
            store8(o + P + 1, w >> (8 * (P - 1)));
            o += nd + 1;
        } else {
            o += P;
        }
    }
    *o = '\0';
    return (int)(o - buf);
}

/* api_fmt_float's careful loop, for the values whose scaled interval has an integer within
 * the margin of an end: for each power of ten p from 10 up, is a multiple of p inside
 * (strictly, or read back by strtof when at the edge)? Kept out of line: it is rare. */
static __attribute__((noinline)) int fmt_float_careful(char *buf, int neg, uint32_t u, float fa,
                                                       int s, double as, double lt, double ht,
                                                       double lw, double hw) {
    int asym = (u & 0x7fffffu) == 0 && u > 0x7fffffu;
    double best = floor_pos(as + 0.5); /* 9 digits: always well inside (interval >= 6 units) */
    int k = 0;
    for (int kk = 1; kk <= 10; kk++) {
        double p = p10_tab[kk + 80], ip = p10_tab[80 - kk]; /* ip ~ 1/p; checks are direct */
        int found = 0;
        double c = floor_pos(as * ip + 0.5) * p; /* the nearest multiple of p first */
        for (int i = 0; i < 3; i++) {
            if (c > lt && c < ht) {
                found = 1;
            } else if (c >= lw && c <= hw) {
                /* at the edge of the interval (a round-half-even tie, or scaling error):
                 * settle it by reading the text back. Rare. */
                char tmp[API_FMT_BUF];
                uint64_t Dc = (uint64_t)(c * ip + 0.5);
                int ndc = ndigits(Dc);
                layout(tmp, 0, Dc, ndc, ndc - 1 + kk - s, 8);
                found = strtof(tmp, NULL) == fa;
            }
            if (found) {
                best = c;
                break;
            }
            /* The interval is symmetric about the value unless the float is a power of two
             * (its lower neighbour is closer): then the nearest multiple failing means every
             * multiple fails. Otherwise try the lowest multiple inside, and the next. */
            if (!asym) break;
            if (i == 0) {
                c = ceil_pos(lw * ip) * p;
                if (c < lw) c += p;
            } else {
                c += p;
            }
        }
        if (!found) break;
        k = kk;
    }
    uint64_t D = (uint64_t)(best * p10_tab[80 - k] + 0.5);
    int nd = ndigits(D);
    return layout(buf, neg, D, nd, nd - 1 + k - s, 8);
}

/* The float's text by double arithmetic: the formatter as it was (its common path, then the
 * careful loop); api_fmt_float's fallback for what its integer path cannot settle. */
static __attribute__((noinline)) int fmt_float_dbl(char *buf, float v) {
    uint32_t u;
    memcpy(&u, &v, sizeof u);
    int neg = (int)(u >> 31);
    u &= 0x7fffffffu;
    if (u >= 0x7f800000u) { /* inf, nan */
        memcpy(buf, "null", 5);
        return 4;
    }
    if (u == 0) {
        buf[0] = '0';
        buf[1] = '\0';
        return 1;
    }
    float fa, fp, fn;
    uint32_t up = u - 1, un = u + 1;
    memcpy(&fa, &u, sizeof fa);
    memcpy(&fp, &up, sizeof fp);
    memcpy(&fn, &un, sizeof fn);
    double a = (double)fa, lo = ((double)fp + a) * 0.5;
    double hi = un >= 0x7f800000u ? a + (a - (double)fp) * 0.5 : ((double)fn + a) * 0.5;

    int e = dec_exp(a);
    int s = 8 - e; /* scale: a*10^s has 9 digits before the point */
    double sc = p10(s);
    double as = a * sc, ls = lo * sc, hs = hi * sc;
    double lt = ls + ls * 1e-15, ht = hs - hs * 1e-15; /* surely inside beyond these */
    double lw = ls - ls * 1e-15, hw = hs + hs * 1e-15; /* surely outside beyond these */

    /* Fast path: the integers surely inside are [L, H] (L <= H: the interval is >= 6 units;
     * all of these are below 2^31: the scaled interval ends below 1.0000002e9). Strip common
     * decimal digits off L-1 and H while a multiple of the next power of ten still lies in
     * [L, H]; then take the multiple nearest the value. When the loose bounds take in another
     * integer (an exact tie at the edge, or scaling error within the margin), the careful
     * loop below settles it. */
    const int64_t Li = (int64_t)lt + 1, Hi0 = (int64_t)ht;
    const int64_t Hi = Hi0 - ((double)Hi0 == ht);
    const int64_t lwi = (int64_t)lw, Lw = lwi + ((double)lwi < lw), Hw = (int64_t)hw;
    if (Lw == Li && Hw == Hi) {
        uint32_t qlo = (uint32_t)(Li - 1), qhi = (uint32_t)Hi;
        /* k = how many digits go. A multiple of 100 inside means one of 10 too, so k <= 2 is
         * the sum of two tests, without a branch; k >= 3 (a short decimal) loops. */
        int k = (qhi / 10u > qlo / 10u) + (qhi / 100u > qlo / 100u);
        if (__builtin_expect(qhi / 1000u > qlo / 1000u, 0)) {
            qlo /= 1000u;
            qhi /= 1000u;
            k = 3;
            while (qhi / 10u > qlo / 10u) {
                qhi /= 10u;
                qlo /= 10u;
                k++;
            }
        }
        /* the multiple of 10^k nearest the value; when it falls outside [L, H] (it is never
         * more than one step out: the value lies inside, 1.5 units or more from each end),
         * the next one inside (the same D as clamping it to the quotients). For k <= 2 the
         * three candidates are worked out beside k and picked by masks (no load, no branch
         * waiting on k). */
        const uint32_t m1 = 0u - (uint32_t)(k >= 1), m2 = 0u - (uint32_t)(k >= 2);
        uint32_t D = (uint32_t)(int64_t)(as + 0.5);
        D ^= (D ^ (uint32_t)(int64_t)(as * p10_tab[79] + 0.5)) & m1;
        D ^= (D ^ (uint32_t)(int64_t)(as * p10_tab[78] + 0.5)) & m2;
        if (__builtin_expect(k >= 3, 0)) D = (uint32_t)(int64_t)(as * p10_tab[80 - k] + 0.5);
        int64_t c = (int64_t)D * p10u[k];
        c += p10u[k] * ((c < Li) - (c > Hi));
        /* D has 9 - k digits: the interval starts at or above 10^8 unless it holds 10^8,
         * which makes k 8 or 9 (at 9, D = 1: the value rounds up to the next decade, and
         * c = 10^9 is written as 10^8 one decade up) */
        if (__builtin_expect(k == 9, 0)) return layout9(buf, neg, 100000000u, 1, 9 - s);
        return layout9(buf, neg, (uint32_t)c, 9 - k, 8 - s);
    }

    return fmt_float_careful(buf, neg, u, fa, s, as, lt, ht, lw, hw);
}

/* Per binade of float32 (exponent field 1..254, index field - 1): e0 = dec_exp of its
 * smallest value, mthr = the smallest significand m (2^23..2^24, with the hidden bit) whose
 * value has decimal exponent e0 + 1 (2^24: none), and for e = e0, e0 + 1 the multiplier
 * 2^(q+32) 10^(8-e) (q = field - 150: the value is m 2^q) as T[i] 2^-r[i], T[i] in
 * [2^63, 2^64) rounded down. scripts/gen_fmt_table.py makes it, with exact rationals and the
 * same double comparison as dec_exp. */
typedef struct {
    uint64_t T[2];
    uint32_t mthr;
    int8_t e0;
    uint8_t r[2];
} fmt_binade;
/* made by scripts/gen_fmt_table.py */
static const fmt_binade fmt_binades[254] = {
    {{0xe0352f62a19e306eu, 0xb35dbf821ae4f38bu}, 0x1000000, -38, {28, 31}}, /* E = 1 */
    {{0xe0352f62a19e306eu, 0xb35dbf821ae4f38bu}, 0x1000000, -38, {27, 30}}, /* E = 2 */
    {{0xe0352f62a19e306eu, 0xb35dbf821ae4f38bu}, 0x1000000, -38, {26, 29}}, /* E = 3 */
    {{0xe0352f62a19e306eu, 0xb35dbf821ae4f38bu}, 0x881ceb, -38, {25, 28}},  /* E = 4 */
    {{0xb35dbf821ae4f38bu, 0x8f7e32ce7bea5c6fu}, 0x1000000, -37, {27, 30}}, /* E = 5 */
    {{0xb35dbf821ae4f38bu, 0x8f7e32ce7bea5c6fu}, 0x1000000, -37, {26, 29}}, /* E = 6 */
    {{0xb35dbf821ae4f38bu, 0x8f7e32ce7bea5c6fu}, 0xaa2425, -37, {25, 28}},  /* E = 7 */
    {{0x8f7e32ce7bea5c6fu, 0xe596b7b0c643c719u}, 0x1000000, -36, {27, 31}}, /* E = 8 */
    {{0x8f7e32ce7bea5c6fu, 0xe596b7b0c643c719u}, 0x1000000, -36, {26, 30}}, /* E = 9 */
    {{0x8f7e32ce7bea5c6fu, 0xe596b7b0c643c719u}, 0xd4ad2e, -36, {25, 29}},  /* E = 10 */
    {{0xe596b7b0c643c719u, 0xb7abc627050305adu}, 0x1000000, -35, {28, 31}}, /* E = 11 */
    {{0xe596b7b0c643c719u, 0xb7abc627050305adu}, 0x1000000, -35, {27, 30}}, /* E = 12 */
    {{0xe596b7b0c643c719u, 0xb7abc627050305adu}, 0x1000000, -35, {26, 29}}, /* E = 13 */
    {{0xe596b7b0c643c719u, 0xb7abc627050305adu}, 0x84ec3d, -35, {25, 28}},  /* E = 14 */
    {{0xb7abc627050305adu, 0x92efd1b8d0cf37beu}, 0x1000000, -34, {27, 30}}, /* E = 15 */
    {{0xb7abc627050305adu, 0x92efd1b8d0cf37beu}, 0x1000000, -34, {26, 29}}, /* E = 16 */
    {{0xb7abc627050305adu, 0x92efd1b8d0cf37beu}, 0xa6274c, -34, {25, 28}},  /* E = 17 */
    {{0x92efd1b8d0cf37beu, 0xeb194f8e1ae525fdu}, 0x1000000, -33, {27, 31}}, /* E = 18 */
    {{0x92efd1b8d0cf37beu, 0xeb194f8e1ae525fdu}, 0x1000000, -33, {26, 30}}, /* E = 19 */
    {{0x92efd1b8d0cf37beu, 0xeb194f8e1ae525fdu}, 0xcfb11f, -33, {25, 29}},  /* E = 20 */
    {{0xeb194f8e1ae525fdu, 0xbc143fa4e250eb31u}, 0x1000000, -32, {28, 31}}, /* E = 21 */
    {{0xeb194f8e1ae525fdu, 0xbc143fa4e250eb31u}, 0x1000000, -32, {27, 30}}, /* E = 22 */
    {{0xeb194f8e1ae525fdu, 0xbc143fa4e250eb31u}, 0x1000000, -32, {26, 29}}, /* E = 23 */
    {{0xeb194f8e1ae525fdu, 0xbc143fa4e250eb31u}, 0x81ceb4, -32, {25, 28}},  /* E = 24 */
    {{0xbc143fa4e250eb31u, 0x96769950b50d88f4u}, 0x1000000, -31, {27, 30}}, /* E = 25 */
    {{0xbc143fa4e250eb31u, 0x96769950b50d88f4u}, 0x1000000, -31, {26, 29}}, /* E = 26 */
    {{0xbc143fa4e250eb31u, 0x96769950b50d88f4u}, 0xa24260, -31, {25, 28}},  /* E = 27 */
    {{0x96769950b50d88f4u, 0xf0bdc21abb48db20u}, 0x1000000, -30, {27, 31}}, /* E = 28 */
    {{0x96769950b50d88f4u, 0xf0bdc21abb48db20u}, 0x1000000, -30, {26, 30}}, /* E = 29 */
    {{0x96769950b50d88f4u, 0xf0bdc21abb48db20u}, 0xcad2f8, -30, {25, 29}},  /* E = 30 */
    {{0xf0bdc21abb48db20u, 0xc097ce7bc90715b3u}, 0x1000000, -29, {28, 31}}, /* E = 31 */
    {{0xf0bdc21abb48db20u, 0xc097ce7bc90715b3u}, 0x1000000, -29, {27, 30}}, /* E = 32 */
    {{0xf0bdc21abb48db20u, 0xc097ce7bc90715b3u}, 0xfd87b6, -29, {26, 29}},  /* E = 33 */
    {{0xc097ce7bc90715b3u, 0x9a130b963a6c115cu}, 0x1000000, -28, {28, 31}}, /* E = 34 */
    {{0xc097ce7bc90715b3u, 0x9a130b963a6c115cu}, 0x1000000, -28, {27, 30}}, /* E = 35 */
    {{0xc097ce7bc90715b3u, 0x9a130b963a6c115cu}, 0x1000000, -28, {26, 29}}, /* E = 36 */
    {{0xc097ce7bc90715b3u, 0x9a130b963a6c115cu}, 0x9e74d2, -28, {25, 28}},  /* E = 37 */
    {{0x9a130b963a6c115cu, 0xf684df56c3e01bc6u}, 0x1000000, -27, {27, 31}}, /* E = 38 */
    {{0x9a130b963a6c115cu, 0xf684df56c3e01bc6u}, 0x1000000, -27, {26, 30}}, /* E = 39 */
    {{0x9a130b963a6c115cu, 0xf684df56c3e01bc6u}, 0xc61207, -27, {25, 29}},  /* E = 40 */
    {{0xf684df56c3e01bc6u, 0xc5371912364ce305u}, 0x1000000, -26, {28, 31}}, /* E = 41 */
    {{0xf684df56c3e01bc6u, 0xc5371912364ce305u}, 0x1000000, -26, {27, 30}}, /* E = 42 */
    {{0xf684df56c3e01bc6u, 0xc5371912364ce305u}, 0xf79688, -26, {26, 29}},  /* E = 43 */
    {{0xc5371912364ce305u, 0x9dc5ada82b70b59du}, 0x1000000, -25, {28, 31}}, /* E = 44 */
    {{0xc5371912364ce305u, 0x9dc5ada82b70b59du}, 0x1000000, -25, {27, 30}}, /* E = 45 */
    {{0xc5371912364ce305u, 0x9dc5ada82b70b59du}, 0x1000000, -25, {26, 29}}, /* E = 46 */
    {{0xc5371912364ce305u, 0x9dc5ada82b70b59du}, 0x9abe15, -25, {25, 28}},  /* E = 47 */
    {{0x9dc5ada82b70b59du, 0xfc6f7c4045812296u}, 0x1000000, -24, {27, 31}}, /* E = 48 */
    {{0x9dc5ada82b70b59du, 0xfc6f7c4045812296u}, 0x1000000, -24, {26, 30}}, /* E = 49 */
    {{0x9dc5ada82b70b59du, 0xfc6f7c4045812296u}, 0xc16d9b, -24, {25, 29}},  /* E = 50 */
    {{0xfc6f7c4045812296u, 0xc9f2c9cd04674edeu}, 0x1000000, -23, {28, 31}}, /* E = 51 */
    {{0xfc6f7c4045812296u, 0xc9f2c9cd04674edeu}, 0x1000000, -23, {27, 30}}, /* E = 52 */
    {{0xfc6f7c4045812296u, 0xc9f2c9cd04674edeu}, 0xf1c901, -23, {26, 29}},  /* E = 53 */
    {{0xc9f2c9cd04674edeu, 0xa18f07d736b90be5u}, 0x1000000, -22, {28, 31}}, /* E = 54 */
    {{0xc9f2c9cd04674edeu, 0xa18f07d736b90be5u}, 0x1000000, -22, {27, 30}}, /* E = 55 */
    {{0xc9f2c9cd04674edeu, 0xa18f07d736b90be5u}, 0x1000000, -22, {26, 29}}, /* E = 56 */
    {{0xc9f2c9cd04674edeu, 0xa18f07d736b90be5u}, 0x971da1, -22, {25, 28}},  /* E = 57 */
    {{0xa18f07d736b90be5u, 0x813f3978f8940984u}, 0x1000000, -21, {27, 30}}, /* E = 58 */
    {{0xa18f07d736b90be5u, 0x813f3978f8940984u}, 0x1000000, -21, {26, 29}}, /* E = 59 */
    {{0xa18f07d736b90be5u, 0x813f3978f8940984u}, 0xbce509, -21, {25, 28}},  /* E = 60 */
    {{0x813f3978f8940984u, 0xcecb8f27f4200f3au}, 0x1000000, -20, {27, 31}}, /* E = 61 */
    {{0x813f3978f8940984u, 0xcecb8f27f4200f3au}, 0x1000000, -20, {26, 30}}, /* E = 62 */
    {{0x813f3978f8940984u, 0xcecb8f27f4200f3au}, 0xec1e4b, -20, {25, 29}},  /* E = 63 */
    {{0xcecb8f27f4200f3au, 0xa56fa5b99019a5c8u}, 0x1000000, -19, {28, 31}}, /* E = 64 */
    {{0xcecb8f27f4200f3au, 0xa56fa5b99019a5c8u}, 0x1000000, -19, {27, 30}}, /* E = 65 */
    {{0xcecb8f27f4200f3au, 0xa56fa5b99019a5c8u}, 0x1000000, -19, {26, 29}}, /* E = 66 */
    {{0xcecb8f27f4200f3au, 0xa56fa5b99019a5c8u}, 0x9392ef, -19, {25, 28}},  /* E = 67 */
    {{0xa56fa5b99019a5c8u, 0x84595161401484a0u}, 0x1000000, -18, {27, 30}}, /* E = 68 */
    {{0xa56fa5b99019a5c8u, 0x84595161401484a0u}, 0x1000000, -18, {26, 29}}, /* E = 69 */
    {{0xa56fa5b99019a5c8u, 0x84595161401484a0u}, 0xb877ab, -18, {25, 28}},  /* E = 70 */
    {{0x84595161401484a0u, 0xd3c21bcecceda100u}, 0x1000000, -17, {27, 31}}, /* E = 71 */
    {{0x84595161401484a0u, 0xd3c21bcecceda100u}, 0x1000000, -17, {26, 30}}, /* E = 72 */
    {{0x84595161401484a0u, 0xd3c21bcecceda100u}, 0xe69595, -17, {25, 29}},  /* E = 73 */
    {{0xd3c21bcecceda100u, 0xa968163f0a57b400u}, 0x1000000, -16, {28, 31}}, /* E = 74 */
    {{0xd3c21bcecceda100u, 0xa968163f0a57b400u}, 0x1000000, -16, {27, 30}}, /* E = 75 */
    {{0xd3c21bcecceda100u, 0xa968163f0a57b400u}, 0x1000000, -16, {26, 29}}, /* E = 76 */
    {{0xd3c21bcecceda100u, 0xa968163f0a57b400u}, 0x901d7d, -16, {25, 28}},  /* E = 77 */
    {{0xa968163f0a57b400u, 0x878678326eac9000u}, 0x1000000, -15, {27, 30}}, /* E = 78 */
    {{0xa968163f0a57b400u, 0x878678326eac9000u}, 0x1000000, -15, {26, 29}}, /* E = 79 */
    {{0xa968163f0a57b400u, 0x878678326eac9000u}, 0xb424dd, -15, {25, 28}},  /* E = 80 */
    {{0x878678326eac9000u, 0xd8d726b7177a8000u}, 0x1000000, -14, {27, 31}}, /* E = 81 */
    {{0x878678326eac9000u, 0xd8d726b7177a8000u}, 0x1000000, -14, {26, 30}}, /* E = 82 */
    {{0x878678326eac9000u, 0xd8d726b7177a8000u}, 0xe12e14, -14, {25, 29}},  /* E = 83 */
    {{0xd8d726b7177a8000u, 0xad78ebc5ac620000u}, 0x1000000, -13, {28, 31}}, /* E = 84 */
    {{0xd8d726b7177a8000u, 0xad78ebc5ac620000u}, 0x1000000, -13, {27, 30}}, /* E = 85 */
    {{0xd8d726b7177a8000u, 0xad78ebc5ac620000u}, 0x1000000, -13, {26, 29}}, /* E = 86 */
    {{0xd8d726b7177a8000u, 0xad78ebc5ac620000u}, 0x8cbccd, -13, {25, 28}},  /* E = 87 */
    {{0xad78ebc5ac620000u, 0x8ac7230489e80000u}, 0x1000000, -12, {27, 30}}, /* E = 88 */
    {{0xad78ebc5ac620000u, 0x8ac7230489e80000u}, 0x1000000, -12, {26, 29}}, /* E = 89 */
    {{0xad78ebc5ac620000u, 0x8ac7230489e80000u}, 0xafec00, -12, {25, 28}},  /* E = 90 */
    {{0x8ac7230489e80000u, 0xde0b6b3a76400000u}, 0x1000000, -11, {27, 31}}, /* E = 91 */
    {{0x8ac7230489e80000u, 0xde0b6b3a76400000u}, 0x1000000, -11, {26, 30}}, /* E = 92 */
    {{0x8ac7230489e80000u, 0xde0b6b3a76400000u}, 0xdbe6ff, -11, {25, 29}},  /* E = 93 */
    {{0xde0b6b3a76400000u, 0xb1a2bc2ec5000000u}, 0x1000000, -10, {28, 31}}, /* E = 94 */
    {{0xde0b6b3a76400000u, 0xb1a2bc2ec5000000u}, 0x1000000, -10, {27, 30}}, /* E = 95 */
    {{0xde0b6b3a76400000u, 0xb1a2bc2ec5000000u}, 0x1000000, -10, {26, 29}}, /* E = 96 */
    {{0xde0b6b3a76400000u, 0xb1a2bc2ec5000000u}, 0x897060, -10, {25, 28}},  /* E = 97 */
    {{0xb1a2bc2ec5000000u, 0x8e1bc9bf04000000u}, 0x1000000, -9, {27, 30}},  /* E = 98 */
    {{0xb1a2bc2ec5000000u, 0x8e1bc9bf04000000u}, 0x1000000, -9, {26, 29}},  /* E = 99 */
    {{0xb1a2bc2ec5000000u, 0x8e1bc9bf04000000u}, 0xabcc78, -9, {25, 28}},   /* E = 100 */
    {{0x8e1bc9bf04000000u, 0xe35fa931a0000000u}, 0x1000000, -8, {27, 31}},  /* E = 101 */
    {{0x8e1bc9bf04000000u, 0xe35fa931a0000000u}, 0x1000000, -8, {26, 30}},  /* E = 102 */
    {{0x8e1bc9bf04000000u, 0xe35fa931a0000000u}, 0xd6bf95, -8, {25, 29}},   /* E = 103 */
    {{0xe35fa931a0000000u, 0xb5e620f480000000u}, 0x1000000, -7, {28, 31}},  /* E = 104 */
    {{0xe35fa931a0000000u, 0xb5e620f480000000u}, 0x1000000, -7, {27, 30}},  /* E = 105 */
    {{0xe35fa931a0000000u, 0xb5e620f480000000u}, 0x1000000, -7, {26, 29}},  /* E = 106 */
    {{0xe35fa931a0000000u, 0xb5e620f480000000u}, 0x8637be, -7, {25, 28}},   /* E = 107 */
    {{0xb5e620f480000000u, 0x9184e72a00000000u}, 0x1000000, -6, {27, 30}},  /* E = 108 */
    {{0xb5e620f480000000u, 0x9184e72a00000000u}, 0x1000000, -6, {26, 29}},  /* E = 109 */
    {{0xb5e620f480000000u, 0x9184e72a00000000u}, 0xa7c5ad, -6, {25, 28}},   /* E = 110 */
    {{0x9184e72a00000000u, 0xe8d4a51000000000u}, 0x1000000, -5, {27, 31}},  /* E = 111 */
    {{0x9184e72a00000000u, 0xe8d4a51000000000u}, 0x1000000, -5, {26, 30}},  /* E = 112 */
    {{0x9184e72a00000000u, 0xe8d4a51000000000u}, 0xd1b718, -5, {25, 29}},   /* E = 113 */
    {{0xe8d4a51000000000u, 0xba43b74000000000u}, 0x1000000, -4, {28, 31}},  /* E = 114 */
    {{0xe8d4a51000000000u, 0xba43b74000000000u}, 0x1000000, -4, {27, 30}},  /* E = 115 */
    {{0xe8d4a51000000000u, 0xba43b74000000000u}, 0x1000000, -4, {26, 29}},  /* E = 116 */
    {{0xe8d4a51000000000u, 0xba43b74000000000u}, 0x83126f, -4, {25, 28}},   /* E = 117 */
    {{0xba43b74000000000u, 0x9502f90000000000u}, 0x1000000, -3, {27, 30}},  /* E = 118 */
    {{0xba43b74000000000u, 0x9502f90000000000u}, 0x1000000, -3, {26, 29}},  /* E = 119 */
    {{0xba43b74000000000u, 0x9502f90000000000u}, 0xa3d70b, -3, {25, 28}},   /* E = 120 */
    {{0x9502f90000000000u, 0xee6b280000000000u}, 0x1000000, -2, {27, 31}},  /* E = 121 */
    {{0x9502f90000000000u, 0xee6b280000000000u}, 0x1000000, -2, {26, 30}},  /* E = 122 */
    {{0x9502f90000000000u, 0xee6b280000000000u}, 0xcccccd, -2, {25, 29}},   /* E = 123 */
    {{0xee6b280000000000u, 0xbebc200000000000u}, 0x1000000, -1, {28, 31}},  /* E = 124 */
    {{0xee6b280000000000u, 0xbebc200000000000u}, 0x1000000, -1, {27, 30}},  /* E = 125 */
    {{0xee6b280000000000u, 0xbebc200000000000u}, 0x1000000, -1, {26, 29}},  /* E = 126 */
    {{0xbebc200000000000u, 0x9896800000000000u}, 0x1000000, 0, {28, 31}},   /* E = 127 */
    {{0xbebc200000000000u, 0x9896800000000000u}, 0x1000000, 0, {27, 30}},   /* E = 128 */
    {{0xbebc200000000000u, 0x9896800000000000u}, 0x1000000, 0, {26, 29}},   /* E = 129 */
    {{0xbebc200000000000u, 0x9896800000000000u}, 0xa00000, 0, {25, 28}},    /* E = 130 */
    {{0x9896800000000000u, 0xf424000000000000u}, 0x1000000, 1, {27, 31}},   /* E = 131 */
    {{0x9896800000000000u, 0xf424000000000000u}, 0x1000000, 1, {26, 30}},   /* E = 132 */
    {{0x9896800000000000u, 0xf424000000000000u}, 0xc80000, 1, {25, 29}},    /* E = 133 */
    {{0xf424000000000000u, 0xc350000000000000u}, 0x1000000, 2, {28, 31}},   /* E = 134 */
    {{0xf424000000000000u, 0xc350000000000000u}, 0x1000000, 2, {27, 30}},   /* E = 135 */
    {{0xf424000000000000u, 0xc350000000000000u}, 0xfa0000, 2, {26, 29}},    /* E = 136 */
    {{0xc350000000000000u, 0x9c40000000000000u}, 0x1000000, 3, {28, 31}},   /* E = 137 */
    {{0xc350000000000000u, 0x9c40000000000000u}, 0x1000000, 3, {27, 30}},   /* E = 138 */
    {{0xc350000000000000u, 0x9c40000000000000u}, 0x1000000, 3, {26, 29}},   /* E = 139 */
    {{0xc350000000000000u, 0x9c40000000000000u}, 0x9c4000, 3, {25, 28}},    /* E = 140 */
    {{0x9c40000000000000u, 0xfa00000000000000u}, 0x1000000, 4, {27, 31}},   /* E = 141 */
    {{0x9c40000000000000u, 0xfa00000000000000u}, 0x1000000, 4, {26, 30}},   /* E = 142 */
    {{0x9c40000000000000u, 0xfa00000000000000u}, 0xc35000, 4, {25, 29}},    /* E = 143 */
    {{0xfa00000000000000u, 0xc800000000000000u}, 0x1000000, 5, {28, 31}},   /* E = 144 */
    {{0xfa00000000000000u, 0xc800000000000000u}, 0x1000000, 5, {27, 30}},   /* E = 145 */
    {{0xfa00000000000000u, 0xc800000000000000u}, 0xf42400, 5, {26, 29}},    /* E = 146 */
    {{0xc800000000000000u, 0xa000000000000000u}, 0x1000000, 6, {28, 31}},   /* E = 147 */
    {{0xc800000000000000u, 0xa000000000000000u}, 0x1000000, 6, {27, 30}},   /* E = 148 */
    {{0xc800000000000000u, 0xa000000000000000u}, 0x1000000, 6, {26, 29}},   /* E = 149 */
    {{0xc800000000000000u, 0xa000000000000000u}, 0x989680, 6, {25, 28}},    /* E = 150 */
    {{0xa000000000000000u, 0x8000000000000000u}, 0x1000000, 7, {27, 30}},   /* E = 151 */
    {{0xa000000000000000u, 0x8000000000000000u}, 0x1000000, 7, {26, 29}},   /* E = 152 */
    {{0xa000000000000000u, 0x8000000000000000u}, 0xbebc20, 7, {25, 28}},    /* E = 153 */
    {{0x8000000000000000u, 0xccccccccccccccccu}, 0x1000000, 8, {27, 31}},   /* E = 154 */
    {{0x8000000000000000u, 0xccccccccccccccccu}, 0x1000000, 8, {26, 30}},   /* E = 155 */
    {{0x8000000000000000u, 0xccccccccccccccccu}, 0xee6b28, 8, {25, 29}},    /* E = 156 */
    {{0xccccccccccccccccu, 0xa3d70a3d70a3d70au}, 0x1000000, 9, {28, 31}},   /* E = 157 */
    {{0xccccccccccccccccu, 0xa3d70a3d70a3d70au}, 0x1000000, 9, {27, 30}},   /* E = 158 */
    {{0xccccccccccccccccu, 0xa3d70a3d70a3d70au}, 0x1000000, 9, {26, 29}},   /* E = 159 */
    {{0xccccccccccccccccu, 0xa3d70a3d70a3d70au}, 0x9502f9, 9, {25, 28}},    /* E = 160 */
    {{0xa3d70a3d70a3d70au, 0x83126e978d4fdf3bu}, 0x1000000, 10, {27, 30}},  /* E = 161 */
    {{0xa3d70a3d70a3d70au, 0x83126e978d4fdf3bu}, 0x1000000, 10, {26, 29}},  /* E = 162 */
    {{0xa3d70a3d70a3d70au, 0x83126e978d4fdf3bu}, 0xba43b8, 10, {25, 28}},   /* E = 163 */
    {{0x83126e978d4fdf3bu, 0xd1b71758e219652bu}, 0x1000000, 11, {27, 31}},  /* E = 164 */
    {{0x83126e978d4fdf3bu, 0xd1b71758e219652bu}, 0x1000000, 11, {26, 30}},  /* E = 165 */
    {{0x83126e978d4fdf3bu, 0xd1b71758e219652bu}, 0xe8d4a6, 11, {25, 29}},   /* E = 166 */
    {{0xd1b71758e219652bu, 0xa7c5ac471b478423u}, 0x1000000, 12, {28, 31}},  /* E = 167 */
    {{0xd1b71758e219652bu, 0xa7c5ac471b478423u}, 0x1000000, 12, {27, 30}},  /* E = 168 */
    {{0xd1b71758e219652bu, 0xa7c5ac471b478423u}, 0x1000000, 12, {26, 29}},  /* E = 169 */
    {{0xd1b71758e219652bu, 0xa7c5ac471b478423u}, 0x9184e8, 12, {25, 28}},   /* E = 170 */
    {{0xa7c5ac471b478423u, 0x8637bd05af6c69b5u}, 0x1000000, 13, {27, 30}},  /* E = 171 */
    {{0xa7c5ac471b478423u, 0x8637bd05af6c69b5u}, 0x1000000, 13, {26, 29}},  /* E = 172 */
    {{0xa7c5ac471b478423u, 0x8637bd05af6c69b5u}, 0xb5e621, 13, {25, 28}},   /* E = 173 */
    {{0x8637bd05af6c69b5u, 0xd6bf94d5e57a42bcu}, 0x1000000, 14, {27, 31}},  /* E = 174 */
    {{0x8637bd05af6c69b5u, 0xd6bf94d5e57a42bcu}, 0x1000000, 14, {26, 30}},  /* E = 175 */
    {{0x8637bd05af6c69b5u, 0xd6bf94d5e57a42bcu}, 0xe35faa, 14, {25, 29}},   /* E = 176 */
    {{0xd6bf94d5e57a42bcu, 0xabcc77118461cefcu}, 0x1000000, 15, {28, 31}},  /* E = 177 */
    {{0xd6bf94d5e57a42bcu, 0xabcc77118461cefcu}, 0x1000000, 15, {27, 30}},  /* E = 178 */
    {{0xd6bf94d5e57a42bcu, 0xabcc77118461cefcu}, 0x1000000, 15, {26, 29}},  /* E = 179 */
    {{0xd6bf94d5e57a42bcu, 0xabcc77118461cefcu}, 0x8e1bca, 15, {25, 28}},   /* E = 180 */
    {{0xabcc77118461cefcu, 0x89705f4136b4a597u}, 0x1000000, 16, {27, 30}},  /* E = 181 */
    {{0xabcc77118461cefcu, 0x89705f4136b4a597u}, 0x1000000, 16, {26, 29}},  /* E = 182 */
    {{0xabcc77118461cefcu, 0x89705f4136b4a597u}, 0xb1a2bd, 16, {25, 28}},   /* E = 183 */
    {{0x89705f4136b4a597u, 0xdbe6fecebdedd5beu}, 0x1000000, 17, {27, 31}},  /* E = 184 */
    {{0x89705f4136b4a597u, 0xdbe6fecebdedd5beu}, 0x1000000, 17, {26, 30}},  /* E = 185 */
    {{0x89705f4136b4a597u, 0xdbe6fecebdedd5beu}, 0xde0b6c, 17, {25, 29}},   /* E = 186 */
    {{0xdbe6fecebdedd5beu, 0xafebff0bcb24aafeu}, 0x1000000, 18, {28, 31}},  /* E = 187 */
    {{0xdbe6fecebdedd5beu, 0xafebff0bcb24aafeu}, 0x1000000, 18, {27, 30}},  /* E = 188 */
    {{0xdbe6fecebdedd5beu, 0xafebff0bcb24aafeu}, 0x1000000, 18, {26, 29}},  /* E = 189 */
    {{0xdbe6fecebdedd5beu, 0xafebff0bcb24aafeu}, 0x8ac724, 18, {25, 28}},   /* E = 190 */
    {{0xafebff0bcb24aafeu, 0x8cbccc096f5088cbu}, 0x1000000, 19, {27, 30}},  /* E = 191 */
    {{0xafebff0bcb24aafeu, 0x8cbccc096f5088cbu}, 0x1000000, 19, {26, 29}},  /* E = 192 */
    {{0xafebff0bcb24aafeu, 0x8cbccc096f5088cbu}, 0xad78ec, 19, {25, 28}},   /* E = 193 */
    {{0x8cbccc096f5088cbu, 0xe12e13424bb40e13u}, 0x1000000, 20, {27, 31}},  /* E = 194 */
    {{0x8cbccc096f5088cbu, 0xe12e13424bb40e13u}, 0x1000000, 20, {26, 30}},  /* E = 195 */
    {{0x8cbccc096f5088cbu, 0xe12e13424bb40e13u}, 0xd8d727, 20, {25, 29}},   /* E = 196 */
    {{0xe12e13424bb40e13u, 0xb424dc35095cd80fu}, 0x1000000, 21, {28, 31}},  /* E = 197 */
    {{0xe12e13424bb40e13u, 0xb424dc35095cd80fu}, 0x1000000, 21, {27, 30}},  /* E = 198 */
    {{0xe12e13424bb40e13u, 0xb424dc35095cd80fu}, 0x1000000, 21, {26, 29}},  /* E = 199 */
    {{0xe12e13424bb40e13u, 0xb424dc35095cd80fu}, 0x878679, 21, {25, 28}},   /* E = 200 */
    {{0xb424dc35095cd80fu, 0x901d7cf73ab0acd9u}, 0x1000000, 22, {27, 30}},  /* E = 201 */
    {{0xb424dc35095cd80fu, 0x901d7cf73ab0acd9u}, 0x1000000, 22, {26, 29}},  /* E = 202 */
    {{0xb424dc35095cd80fu, 0x901d7cf73ab0acd9u}, 0xa96817, 22, {25, 28}},   /* E = 203 */
    {{0x901d7cf73ab0acd9u, 0xe69594bec44de15bu}, 0x1000000, 23, {27, 31}},  /* E = 204 */
    {{0x901d7cf73ab0acd9u, 0xe69594bec44de15bu}, 0x1000000, 23, {26, 30}},  /* E = 205 */
    {{0x901d7cf73ab0acd9u, 0xe69594bec44de15bu}, 0xd3c21c, 23, {25, 29}},   /* E = 206 */
    {{0xe69594bec44de15bu, 0xb877aa3236a4b449u}, 0x1000000, 24, {28, 31}},  /* E = 207 */
    {{0xe69594bec44de15bu, 0xb877aa3236a4b449u}, 0x1000000, 24, {27, 30}},  /* E = 208 */
    {{0xe69594bec44de15bu, 0xb877aa3236a4b449u}, 0x1000000, 24, {26, 29}},  /* E = 209 */
    {{0xe69594bec44de15bu, 0xb877aa3236a4b449u}, 0x845952, 24, {25, 28}},   /* E = 210 */
    {{0xb877aa3236a4b449u, 0x9392ee8e921d5d07u}, 0x1000000, 25, {27, 30}},  /* E = 211 */
    {{0xb877aa3236a4b449u, 0x9392ee8e921d5d07u}, 0x1000000, 25, {26, 29}},  /* E = 212 */
    {{0xb877aa3236a4b449u, 0x9392ee8e921d5d07u}, 0xa56fa6, 25, {25, 28}},   /* E = 213 */
    {{0x9392ee8e921d5d07u, 0xec1e4a7db69561a5u}, 0x1000000, 26, {27, 31}},  /* E = 214 */
    {{0x9392ee8e921d5d07u, 0xec1e4a7db69561a5u}, 0x1000000, 26, {26, 30}},  /* E = 215 */
    {{0x9392ee8e921d5d07u, 0xec1e4a7db69561a5u}, 0xcecb90, 26, {25, 29}},   /* E = 216 */
    {{0xec1e4a7db69561a5u, 0xbce5086492111aeau}, 0x1000000, 27, {28, 31}},  /* E = 217 */
    {{0xec1e4a7db69561a5u, 0xbce5086492111aeau}, 0x1000000, 27, {27, 30}},  /* E = 218 */
    {{0xec1e4a7db69561a5u, 0xbce5086492111aeau}, 0x1000000, 27, {26, 29}},  /* E = 219 */
    {{0xec1e4a7db69561a5u, 0xbce5086492111aeau}, 0x813f3a, 27, {25, 28}},   /* E = 220 */
    {{0xbce5086492111aeau, 0x971da05074da7beeu}, 0x1000000, 28, {27, 30}},  /* E = 221 */
    {{0xbce5086492111aeau, 0x971da05074da7beeu}, 0x1000000, 28, {26, 29}},  /* E = 222 */
    {{0xbce5086492111aeau, 0x971da05074da7beeu}, 0xa18f08, 28, {25, 28}},   /* E = 223 */
    {{0x971da05074da7beeu, 0xf1c90080baf72cb1u}, 0x1000000, 29, {27, 31}},  /* E = 224 */
    {{0x971da05074da7beeu, 0xf1c90080baf72cb1u}, 0x1000000, 29, {26, 30}},  /* E = 225 */
    {{0x971da05074da7beeu, 0xf1c90080baf72cb1u}, 0xc9f2ca, 29, {25, 29}},   /* E = 226 */
    {{0xf1c90080baf72cb1u, 0xc16d9a0095928a27u}, 0x1000000, 30, {28, 31}},  /* E = 227 */
    {{0xf1c90080baf72cb1u, 0xc16d9a0095928a27u}, 0x1000000, 30, {27, 30}},  /* E = 228 */
    {{0xf1c90080baf72cb1u, 0xc16d9a0095928a27u}, 0xfc6f7d, 30, {26, 29}},   /* E = 229 */
    {{0xc16d9a0095928a27u, 0x9abe14cd44753b52u}, 0x1000000, 31, {28, 31}},  /* E = 230 */
    {{0xc16d9a0095928a27u, 0x9abe14cd44753b52u}, 0x1000000, 31, {27, 30}},  /* E = 231 */
    {{0xc16d9a0095928a27u, 0x9abe14cd44753b52u}, 0x1000000, 31, {26, 29}},  /* E = 232 */
    {{0xc16d9a0095928a27u, 0x9abe14cd44753b52u}, 0x9dc5ae, 31, {25, 28}},   /* E = 233 */
    {{0x9abe14cd44753b52u, 0xf79687aed3eec551u}, 0x1000000, 32, {27, 31}},  /* E = 234 */
    {{0x9abe14cd44753b52u, 0xf79687aed3eec551u}, 0x1000000, 32, {26, 30}},  /* E = 235 */
    {{0x9abe14cd44753b52u, 0xf79687aed3eec551u}, 0xc5371a, 32, {25, 29}},   /* E = 236 */
    {{0xf79687aed3eec551u, 0xc612062576589ddau}, 0x1000000, 33, {28, 31}},  /* E = 237 */
    {{0xf79687aed3eec551u, 0xc612062576589ddau}, 0x1000000, 33, {27, 30}},  /* E = 238 */
    {{0xf79687aed3eec551u, 0xc612062576589ddau}, 0xf684e0, 33, {26, 29}},   /* E = 239 */
    {{0xc612062576589ddau, 0x9e74d1b791e07e48u}, 0x1000000, 34, {28, 31}},  /* E = 240 */
    {{0xc612062576589ddau, 0x9e74d1b791e07e48u}, 0x1000000, 34, {27, 30}},  /* E = 241 */
    {{0xc612062576589ddau, 0x9e74d1b791e07e48u}, 0x1000000, 34, {26, 29}},  /* E = 242 */
    {{0xc612062576589ddau, 0x9e74d1b791e07e48u}, 0x9a130c, 34, {25, 28}},   /* E = 243 */
    {{0x9e74d1b791e07e48u, 0xfd87b5f28300ca0du}, 0x1000000, 35, {27, 31}},  /* E = 244 */
    {{0x9e74d1b791e07e48u, 0xfd87b5f28300ca0du}, 0x1000000, 35, {26, 30}},  /* E = 245 */
    {{0x9e74d1b791e07e48u, 0xfd87b5f28300ca0du}, 0xc097cf, 35, {25, 29}},   /* E = 246 */
    {{0xfd87b5f28300ca0du, 0xcad2f7f5359a3b3eu}, 0x1000000, 36, {28, 31}},  /* E = 247 */
    {{0xfd87b5f28300ca0du, 0xcad2f7f5359a3b3eu}, 0x1000000, 36, {27, 30}},  /* E = 248 */
    {{0xfd87b5f28300ca0du, 0xcad2f7f5359a3b3eu}, 0xf0bdc3, 36, {26, 29}},   /* E = 249 */
    {{0xcad2f7f5359a3b3eu, 0xa2425ff75e14fc31u}, 0x1000000, 37, {28, 31}},  /* E = 250 */
    {{0xcad2f7f5359a3b3eu, 0xa2425ff75e14fc31u}, 0x1000000, 37, {27, 30}},  /* E = 251 */
    {{0xcad2f7f5359a3b3eu, 0xa2425ff75e14fc31u}, 0x1000000, 37, {26, 29}},  /* E = 252 */
    {{0xcad2f7f5359a3b3eu, 0xa2425ff75e14fc31u}, 0x96769a, 37, {25, 28}},   /* E = 253 */
    {{0xa2425ff75e14fc31u, 0x81ceb32c4b43fcf4u}, 0x1000000, 38, {27, 30}},  /* E = 254 */
};

int api_fmt_float(char *buf, float v) {
    uint32_t u;
    memcpy(&u, &v, sizeof u);
    const int neg = (int)(u >> 31);
    u &= 0x7fffffffu;
    if (u - 0x800000u >= 0x7f000000u) return fmt_float_dbl(buf, v); /* 0, subnormal, inf, nan */
    /* Normal floats in 64-bit integers: the value scaled to nine digits before the point, in
     * fixed point with 32 bits after it (X), and the ends of its rounding interval (LS, HS),
     * each within 3 units of 2^-32 below the exact value. The double path decides from
     * doubles within 1.5e-6 (of a unit) of these; where an end lies within 2^-18 (3.8e-6) of
     * an integer, or the value's multiple of 10^k within 2^-20 of a half (a tie), its decision
     * could differ, and it is asked instead: rare (0.1 % of a spectrum's values), but every
     * float whose interval ends are short decimals (the whole numbers, and all from about
     * 2^21 to 10^9). Elsewhere both take the same L, H, k and D, so the same text. */
    const fmt_binade *b = &fmt_binades[(u >> 23) - 1];
    const uint32_t m = (u & 0x7fffffu) | 0x800000u;
    const int up = m >= b->mthr, r = b->r[up];
    const int e = b->e0 + up;
    const uint64_t T = b->T[up];
    const uint64_t X = (uint64_t)(((unsigned __int128)m * T) >> r);
    const uint64_t hu = T >> (r + 1); /* half the gap to the next float above */
    /* the gap below is half as wide at a power of two (but the smallest normal) */
    const uint64_t hl = (m == 0x800000u && u > 0xffffffu) ? hu >> 1 : hu;
    const uint64_t LS = X - hl, HS = X + hu;
    const uint64_t M = 1u << 14, F = 0xffffffffu;
    int bad = (((LS + M) & F) < 2 * M) | (((HS + M) & F) < 2 * M);
    const int64_t Li = (int64_t)(LS >> 32) + 1, Hi = (int64_t)(HS >> 32);
    uint32_t qlo = (uint32_t)(Li - 1), qhi = (uint32_t)Hi;
    int k = (qhi / 10u > qlo / 10u) + (qhi / 100u > qlo / 100u);
    const uint64_t m1 = 0u - (uint64_t)(k >= 1), m2 = 0u - (uint64_t)(k >= 2);
    uint64_t Y = X;
    Y ^= (Y ^ (X / 10u)) & m1;
    Y ^= (Y ^ (X / 100u)) & m2;
    if (__builtin_expect(qhi / 1000u > qlo / 1000u, 0)) {
        qlo /= 1000u;
        qhi /= 1000u;
        k = 3;
        while (qhi / 10u > qlo / 10u) {
            qhi /= 10u;
            qlo /= 10u;
            k++;
        }
        Y = X / (uint64_t)p10u[k];
    }
    bad |= ((uint32_t)Y - (0x80000000u - 0x1000u)) < 0x2000u; /* within 2^-20 of a half */
    if (__builtin_expect(bad, 0)) return fmt_float_dbl(buf, v);
    /* the multiple of 10^k nearest the value, or the next one inside [L, H] */
    int64_t c = (int64_t)((Y + 0x80000000u) >> 32) * p10u[k];
    c += p10u[k] * ((c < Li) - (c > Hi));
    if (__builtin_expect(k == 9, 0)) return layout9(buf, neg, 100000000u, 1, e + 1);
    return layout9(buf, neg, (uint32_t)c, 9 - k, e);
}

int api_fmt_double(char *buf, double v) {
    if (!isfinite(v)) {
        memcpy(buf, "null", 5);
        return 4;
    }
    if (v == 0) {
        buf[0] = '0';
        buf[1] = '\0';
        return 1;
    }
    int neg = v < 0;
    double a = fabs(v);
    if (a < 1e15 && a == (double)(uint64_t)a) { /* integers (frequencies k*df): exact digits */
        uint64_t m = (uint64_t)a;
        int k = 0;
        while (m % 10 == 0) {
            m /= 10;
            k++;
        }
        int nd = ndigits(m);
        return layout(buf, neg, m, nd, nd - 1 + k, 14);
    }
    if (a < 1e-60 || a > 1e60) {
        char tmp[40];
        int n = snprintf(tmp, sizeof tmp, "%.15g", v);
        memcpy(buf, tmp, (size_t)n + 1);
        return n;
    }
    int e = dec_exp(a);
    int s = 14 - e;
    double as = s <= P10_MAX ? a * p10(s) : a * 1e40 * p10(s - 40);
    uint64_t m = (uint64_t)(as + 0.5);
    if (m >= 1000000000000000ull) { /* rounded up to 10^15 */
        m /= 10;
        s--;
    }
    int k = 0;
    while (m % 10 == 0) {
        m /= 10;
        k++;
    }
    int nd = ndigits(m);
    return layout(buf, neg, m, nd, nd - 1 + k - s, 14);
}
