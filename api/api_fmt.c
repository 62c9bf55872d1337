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
 * Speed (issue 15: it is most of the write phase's CPU): the float's common path is written
 * for few instructions and no data-dependent branches (k <= 2 digits stripped by two tests,
 * the nine digits from one fixed-point product, the text from block copies at computed
 * offsets); it decides exactly as the loop it replaced (same doubles, same bounds), which
 * bench/write_bench checks byte for byte on all 2^32 floats (--exhaustive). */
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
    1e-80, 1e-79, 1e-78, 1e-77, 1e-76, 1e-75, 1e-74, 1e-73, 1e-72, 1e-71,
    1e-70, 1e-69, 1e-68, 1e-67, 1e-66, 1e-65, 1e-64, 1e-63, 1e-62, 1e-61,
    1e-60, 1e-59, 1e-58, 1e-57, 1e-56, 1e-55, 1e-54, 1e-53, 1e-52, 1e-51,
    1e-50, 1e-49, 1e-48, 1e-47, 1e-46, 1e-45, 1e-44, 1e-43, 1e-42, 1e-41,
    1e-40, 1e-39, 1e-38, 1e-37, 1e-36, 1e-35, 1e-34, 1e-33, 1e-32, 1e-31,
    1e-30, 1e-29, 1e-28, 1e-27, 1e-26, 1e-25, 1e-24, 1e-23, 1e-22, 1e-21,
    1e-20, 1e-19, 1e-18, 1e-17, 1e-16, 1e-15, 1e-14, 1e-13, 1e-12, 1e-11,
    1e-10, 1e-9, 1e-8, 1e-7, 1e-6, 1e-5, 1e-4, 1e-3, 1e-2, 1e-1,
    1e0, 1e1, 1e2, 1e3, 1e4, 1e5, 1e6, 1e7, 1e8, 1e9,
    1e10, 1e11, 1e12, 1e13, 1e14, 1e15, 1e16, 1e17, 1e18, 1e19,
    1e20, 1e21, 1e22, 1e23, 1e24, 1e25, 1e26, 1e27, 1e28, 1e29,
    1e30, 1e31, 1e32, 1e33, 1e34, 1e35, 1e36, 1e37, 1e38, 1e39,
    1e40, 1e41, 1e42, 1e43, 1e44, 1e45, 1e46, 1e47, 1e48, 1e49,
    1e50, 1e51, 1e52, 1e53, 1e54, 1e55, 1e56, 1e57, 1e58, 1e59,
    1e60, 1e61, 1e62, 1e63, 1e64, 1e65, 1e66, 1e67, 1e68, 1e69,
    1e70, 1e71, 1e72, 1e73, 1e74, 1e75, 1e76, 1e77, 1e78, 1e79,
    1e80,
};

static inline double p10(int k) { return p10_tab[k + 80]; }

/* floor and ceil for 0 <= x < 2^63 by truncation: no libm call (baseline x86-64 has no
 * roundsd). */
static inline double floor_pos(double x) { return (double)(int64_t)x; }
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
    while (D >= 10000) D /= 10000, nd += 4;
    while (D >= 10) D /= 10, nd++;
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
    if (D >= 10) memcpy(p - 2, digits2 + 2 * D, 2);
    else p[-1] = (char)('0' + D);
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

static inline void store8(char *p, uint64_t v) { memcpy(p, &v, 8); }

/* The text of a float's nd significant digits (1..9), given as c9 < 10^9: those digits
 * followed by 9 - nd zeros (so c9 >= 10^8), the first digit of decimal exponent E; what
 * layout() writes for them with fixed_max 8. Written for latency: the first digit and the
 * other eight (an 8-byte word, two digits per multiply and table load, from c9 / 10^8 as a
 * 7.57 fixed-point number: the multiplier 2^57 / 10^8 rounded up is exact for every c9 <
 * 10^9, checked exhaustively) stay in registers and go out as stores at computed offsets,
 * never written and read back (a 16-byte load of narrower stores stalls), with no branch on
 * the digits beyond the layout's form. May scribble up to API_FMT_BUF bytes past buf. */
static int layout9(char *buf, int neg, uint32_t c9, int nd, int E) {
    const uint64_t M57 = (1ull << 57) - 1;
    uint64_t t = (uint64_t)c9 * 1441151881u;
    const char d0 = (char)('0' + (t >> 57));
    uint16_t pr[4];
    for (int i = 0; i < 4; i++) {
        t = (t & M57) * 100;
        memcpy(&pr[i], digits2 + 2 * (t >> 57), 2);
    }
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
    } else if (E < 0) { /* 0.000ddd */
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

int api_fmt_float(char *buf, float v) {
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
