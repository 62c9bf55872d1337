/* api_fmt_float as it was before the write-phase work of issue 15 (api/api_fmt.c at that
 * commit, names prefixed old_): the reference write_bench holds the new one to, byte for byte,
 * and times beside it. Not used by the project. */
#ifndef FMT_OLD_H
#define FMT_OLD_H
#include "api.h"
#include <stdint.h>
#include <stdlib.h>
#include <string.h>

#define old_P10_MIN (-80)
#define old_P10_MAX 80
/* 10^k for k in [-80, 80] at index k + 80; the compiler rounds each literal correctly. */
static const double old_p10_tab[] = {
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

static inline double old_p10(int k) {
    return old_p10_tab[k + 80];
}

/* floor and ceil for 0 <= x < 2^63 by truncation: no libm call (baseline x86-64 has no
 * roundsd). */
static inline double old_floor_pos(double x) {
    return (double)(int64_t)x;
}
static inline double old_ceil_pos(double x) {
    double t = (double)(int64_t)x;
    return t < x ? t + 1 : t;
}

static const char old_digits2[201] =
    "00010203040506070809101112131415161718192021222324252627282930313233343536373839"
    "40414243444546474849505152535455565758596061626364656667686970717273747576777879"
    "8081828384858687888990919293949596979899";

/* Decimal exponent of a > 0 (finite, normal double): floor(log10(a)). */
static inline int old_dec_exp(double a) {
    uint64_t bits;
    memcpy(&bits, &a, sizeof bits);
    int e2 = (int)((bits >> 52) & 0x7ff) - 1023;
    int e = (e2 * 1233) >> 12; /* floor(e2 * log10(2)), possibly one low */
    if (e + 1 <= old_P10_MAX && a >= old_p10(e + 1)) e++;
    return e;
}

static inline int old_ndigits(uint64_t D) {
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
static int old_layout(char *buf, int neg, uint64_t D, int nd, int E, int fixed_max) {
    char dg[64]; /* digits at [16, 16+nd); 16-byte copies may read up to dg + 16 + 15 + 16 */
    char *q = dg + 16, *p = q + nd; /* digits right-aligned to end at q + nd */
    while (D >= 100) {
        unsigned r = (unsigned)(D % 100);
        D /= 100;
        p -= 2;
        memcpy(p, old_digits2 + 2 * r, 2);
    }
    if (D >= 10)
        memcpy(p - 2, old_digits2 + 2 * D, 2);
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
            memcpy(o, old_digits2 + 2 * x, 2);
            o += 2;
        } else if (x >= 10) {
            memcpy(o, old_digits2 + 2 * x, 2);
            o += 2;
        } else {
            *o++ = (char)('0' + x);
        }
    }
    *o = '\0';
    return (int)(o - buf);
}

static int old_fmt_float(char *buf, float v) {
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

    int e = old_dec_exp(a);
    int s = 8 - e; /* scale: a*10^s has 9 digits before the point */
    double sc = old_p10(s);
    double as = a * sc, ls = lo * sc, hs = hi * sc;
    double lt = ls + ls * 1e-15, ht = hs - hs * 1e-15; /* surely inside beyond these */
    double lw = ls - ls * 1e-15, hw = hs + hs * 1e-15; /* surely outside beyond these */

    /* Fast path: the integers surely inside are [L, H] (L <= H: the interval is >= 6 units).
     * Strip common decimal digits off L-1 and H while a multiple of the next power of ten
     * still lies in [L, H]; then take the multiple nearest the value. When the loose bounds
     * take in another integer (an exact tie at the edge, or scaling error within the margin),
     * the careful loop below settles it. */
    uint64_t L = (uint64_t)lt + 1, H = (uint64_t)ht;
    if ((double)H == ht) H--;
    uint64_t Lw = (uint64_t)lw + ((double)(uint64_t)lw < lw), Hw = (uint64_t)hw;
    if (Lw == L && Hw == H) {
        uint64_t qlo = L - 1, qhi = H;
        int k = 0;
        while (qhi / 10 > qlo / 10) {
            qhi /= 10;
            qlo /= 10;
            k++;
        }
        uint64_t D = (uint64_t)(as * old_p10_tab[80 - k] + 0.5);
        if (D <= qlo) D = qlo + 1;
        if (D > qhi) D = qhi;
        int nd = old_ndigits(D);
        return old_layout(buf, neg, D, nd, nd - 1 + k - s, 8);
    }

    int asym = (u & 0x7fffffu) == 0 && u > 0x7fffffu;
    double best = old_floor_pos(as + 0.5); /* 9 digits: always well inside (interval >= 6 units) */
    int k = 0;
    for (int kk = 1; kk <= 10; kk++) {
        double p = old_p10_tab[kk + 80],
               ip = old_p10_tab[80 - kk]; /* ip ~ 1/p; checks are direct */
        int found = 0;
        double c = old_floor_pos(as * ip + 0.5) * p; /* the nearest multiple of p first */
        for (int i = 0; i < 3; i++) {
            if (c > lt && c < ht) {
                found = 1;
            } else if (c >= lw && c <= hw) {
                /* at the edge of the interval (a round-half-even tie, or scaling error):
                 * settle it by reading the text back. Rare. */
                char tmp[API_FMT_BUF];
                uint64_t Dc = (uint64_t)(c * ip + 0.5);
                int ndc = old_ndigits(Dc);
                old_layout(tmp, 0, Dc, ndc, ndc - 1 + kk - s, 8);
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
                c = old_ceil_pos(lw * ip) * p;
                if (c < lw) c += p;
            } else {
                c += p;
            }
        }
        if (!found) break;
        k = kk;
    }
    uint64_t D = (uint64_t)(best * old_p10_tab[80 - k] + 0.5);
    int nd = old_ndigits(D);
    return old_layout(buf, neg, D, nd, nd - 1 + k - s, 8);
}

#endif
