/* Shortest round-trip text of a double, byte for byte what Python's repr(float) gives (included by csv_text.c).
 *
 * The algorithm is Schubfach (Raffaello Giulietti, "The Schubfach way to render doubles", 2020), written here
 * from the paper. A finite double v = c * 2^q has the rounding interval R of the reals that round to it
 * (half-way to each neighbour, end points included when c is even, as round-half-even reads them). With
 * k = floor(log10(2^q)) (floor(log10(3/4 * 2^q)) at the asymmetric interval of a power of two) the interval,
 * scaled by 10^-k, is at least 1 and less than 10 wide: the shortest decimal in R is the one multiple of 10
 * in it (times 10^k; trailing zeros are dropped after), if there is one, else s = floor(v * 10^-k) or s + 1.
 * Schubfach gets 4 * v * 10^-k and the two end points of R, scaled alike, by one multiplication each with g,
 * a 126-bit over-approximation of 10^-k (g = floor(10^-k * 2^(125 - floor(log2 10^-k))) + 1), rounded to
 * odd: the floor, with the lowest bit set when the real value is not an integer (sd_rop). The paper proves
 * that these rounded values order exactly as the real ones against the candidates 4s, 4(s+1),
 * 40*floor(s/10) and 40*floor(s/10)+40, ties included, for every double, so
 * the choice below is exact: the shortest decimal in R, and of two of the same length the one nearest v,
 * the even one at a tie. That is what David Gay's dtoa mode 0 (CPython's repr, 'r' in PyOS_double_to_string)
 * returns. One difference from the paper's Java code: this one always tries the shorter multiple of 10
 * (Java keeps two digits for the tiny subnormals, Python does not: 5e-324, not 4.9e-324).
 *
 * The g table is computed at module initialisation with exact big-integer arithmetic (sd_init), not typed
 * in; tests/test_float_text.py checks it, and the three floor(log) multipliers, against Python's integers,
 * and the text against repr() for millions of doubles. The digits are then laid out as format_float_short
 * in CPython's Python/pystrtod.c does for repr: positional for -4 < decpt <= 16, else d.ddde+XX.
 *
 * Needs unsigned __int128 (gcc and clang on 64-bit targets); elsewhere SHORTEST_DOUBLE_AVAILABLE is 0 and
 * csv_text.c keeps PyOS_double_to_string.
 */
#ifndef SHORTEST_DOUBLE_H
#define SHORTEST_DOUBLE_H

#include <stdint.h>
#include <string.h>

#if defined(__GNUC__) && defined(__SIZEOF_INT128__)
#define SHORTEST_DOUBLE_AVAILABLE 1

typedef unsigned __int128 sd_u128;

#define SD_Q_MIN (-1074)               /* exponent q of the subnormals and the smallest normals */
#define SD_C_MIN (UINT64_C(1) << 52)   /* significand c of a power of two */
#define SD_E_MIN (-292)                /* range of the exponents e = -k of the 10^e that g approximates */
#define SD_E_MAX 324
/* floor(q * log10 2), floor(q * log10 2 + log10 3/4), floor(e * log2 10) for |q| <= 1100, |e| <= 330, as
 * (x * M - B) >> S; the multipliers are floor(log10 2 * 2^41) etc., checked exhaustively by the tests.
 * ">>" of a negative value is an arithmetic shift (a floor) with gcc and clang. */
#define SD_LOG10_2_M INT64_C(661971961083)
#define SD_LOG10_3_4_B INT64_C(274743187320)
#define SD_LOG2_10_M INT64_C(913124641741)

static int sd_flog10pow2(int q) { return (int)(((int64_t)q * SD_LOG10_2_M) >> 41); }
static int sd_flog10_three_quarters_pow2(int q) {
    return (int)(((int64_t)q * SD_LOG10_2_M - SD_LOG10_3_4_B) >> 41);
}
static int sd_flog2pow10(int e) { return (int)(((int64_t)e * SD_LOG2_10_M) >> 38); }

/* g of 10^e as g_hi * 2^63 + g_lo (63 bits each), for e = SD_E_MIN ... SD_E_MAX; filled by sd_init. */
static uint64_t sd_g_hi[SD_E_MAX - SD_E_MIN + 1], sd_g_lo[SD_E_MAX - SD_E_MIN + 1];
static int sd_ready = 0;
static char sd_pairs[200]; /* "00" "01" ... "99", filled by sd_init */
#define SD_MASK63 ((UINT64_C(1) << 63) - 1)

/* -- exact big integers for sd_init: little-endian 32-bit limbs; 10^330 has 1097 bits -------------------- */
#define SD_LIMBS 40
typedef struct { uint32_t limb[SD_LIMBS]; } sd_big;

static void sd_big_times10(sd_big *x) {
    uint64_t carry = 0;
    for (int i = 0; i < SD_LIMBS; i++) {
        uint64_t v = (uint64_t)x->limb[i] * 10 + carry;
        x->limb[i] = (uint32_t)v;
        carry = v >> 32;
    }
}
static int sd_big_bits(const sd_big *x) {
    for (int i = SD_LIMBS - 1; i >= 0; i--)
        if (x->limb[i]) {
            int b = 32;
            while (!(x->limb[i] >> (b - 1))) b--;
            return i * 32 + b;
        }
    return 0;
}
static int sd_big_bit(const sd_big *x, int n) { return (int)((x->limb[n / 32] >> (n % 32)) & 1); }
static int sd_big_less(const sd_big *a, const sd_big *b) {
    for (int i = SD_LIMBS - 1; i >= 0; i--)
        if (a->limb[i] != b->limb[i]) return a->limb[i] < b->limb[i];
    return 0;
}
static void sd_big_sub(sd_big *a, const sd_big *b) { /* a -= b, a >= b */
    int64_t borrow = 0;
    for (int i = 0; i < SD_LIMBS; i++) {
        int64_t v = (int64_t)a->limb[i] - b->limb[i] - borrow;
        borrow = v < 0;
        a->limb[i] = (uint32_t)(v + (borrow ? (INT64_C(1) << 32) : 0));
    }
}
static void sd_big_twice(sd_big *a) {
    uint32_t carry = 0;
    for (int i = 0; i < SD_LIMBS; i++) {
        uint32_t next = a->limb[i] >> 31;
        a->limb[i] = (a->limb[i] << 1) | carry;
        carry = next;
    }
}

/* Fill the g table: for e >= 0 the top 126 bits of 10^e (10^e shifted left when shorter), for e < 0 the
 * 126-bit quotient 2^(125 + L) / 10^-e by long division, L the bit length of 10^-e; both plus one. */
static void sd_init(void) {
    if (sd_ready) return;
    for (int i = 0; i < 100; i++) sd_pairs[2 * i] = (char)('0' + i / 10), sd_pairs[2 * i + 1] = (char)('0' + i % 10);
    sd_big p;
    memset(&p, 0, sizeof p);
    p.limb[0] = 1;
    for (int e = 0; e <= (SD_E_MAX > -SD_E_MIN ? SD_E_MAX : -SD_E_MIN); e++) {
        int bits = sd_big_bits(&p);
        if (e <= SD_E_MAX) { /* floor(10^e * 2^(126 - bits)) */
            sd_u128 g = 0;
            if (bits <= 126) {
                for (int i = 3; i >= 0; i--) g = (g << 32) | p.limb[i];
                g <<= 126 - bits;
            } else {
                for (int n = bits - 1; n >= bits - 126; n--) g = (g << 1) | (sd_u128)sd_big_bit(&p, n);
            }
            g += 1;
            sd_g_hi[e - SD_E_MIN] = (uint64_t)(g >> 63), sd_g_lo[e - SD_E_MIN] = (uint64_t)g & SD_MASK63;
        }
        if (e > 0 && -e >= SD_E_MIN) { /* floor(2^(125 + bits) / 10^e): 2^(bits-1) < 10^e < 2^bits */
            sd_big r;
            memset(&r, 0, sizeof r);
            r.limb[bits / 32] = UINT32_C(1) << (bits % 32);
            sd_big_sub(&r, &p);
            sd_u128 g = 1;
            for (int i = 0; i < 125; i++) {
                sd_big_twice(&r);
                g <<= 1;
                if (!sd_big_less(&r, &p)) sd_big_sub(&r, &p), g |= 1;
            }
            g += 1;
            sd_g_hi[-e - SD_E_MIN] = (uint64_t)(g >> 63), sd_g_lo[-e - SD_E_MIN] = (uint64_t)g & SD_MASK63;
        }
        sd_big_times10(&p);
    }
    sd_ready = 1;
}

/* floor(g cp / 2^127) rounded to odd, g = g_hi 2^63 + g_lo, as the paper computes it: the sticky bit comes
 * from g_hi cp and the high half of g_lo cp only, not from the low half of g_lo cp. That drops the excess
 * of g over the exact scaled power of ten (g is at most 1 too big), so an exactly representable scaled value,
 * e.g. a tie when 10^-k = 10, stays an integer; the paper proves the result is the rounding to odd of the
 * real scaled value for every cp used here. (A sticky bit over the whole product gets such ties wrong.) */
static inline uint64_t sd_rop(uint64_t g_hi, uint64_t g_lo, uint64_t cp) {
    uint64_t x1 = (uint64_t)(((sd_u128)g_lo * cp) >> 64);
    sd_u128 y = (sd_u128)g_hi * cp;
    uint64_t z = ((uint64_t)y >> 1) + x1;
    uint64_t vbp = (uint64_t)(y >> 64) + (z >> 63);
    return vbp | (((z & SD_MASK63) + SD_MASK63) >> 63);
}

/* The shortest decimal f * 10^e of c * 2^q (c > 0), nearest of its length, even at a tie; f may end in 0. */
static inline void sd_decimal(int q, uint64_t c, uint64_t *f, int *e) {
    uint64_t out = c & 1; /* odd c: the end points of R round away, they are outside */
    uint64_t cb = c << 2, cbr = cb + 2, cbl;
    int k;
    if (c != SD_C_MIN || q == SD_Q_MIN) {
        cbl = cb - 2;
        k = sd_flog10pow2(q);
    } else { /* a power of two: the neighbour below is half as far */
        cbl = cb - 1;
        k = sd_flog10_three_quarters_pow2(q);
    }
    int h = q + sd_flog2pow10(-k) + 2; /* 1 ... 4 */
    uint64_t g_hi = sd_g_hi[-k - SD_E_MIN], g_lo = sd_g_lo[-k - SD_E_MIN];
    uint64_t vb = sd_rop(g_hi, g_lo, cb << h);   /* 4 v 10^-k, rounded to odd */
    uint64_t vbl = sd_rop(g_hi, g_lo, cbl << h); /* the end points of R, alike */
    uint64_t vbr = sd_rop(g_hi, g_lo, cbr << h);
    uint64_t s = vb >> 2;
    *e = k;
    uint64_t sp10 = s / 10 * 10, tp10 = sp10 + 10; /* the multiples of 10 next to v 10^-k */
    int upin = vbl + out <= sp10 << 2, wpin = (tp10 << 2) + out <= vbr;
    if (upin != wpin) { /* R holds exactly one (it is less than 10 wide): one digit fewer */
        *f = upin ? sp10 : tp10;
        return;
    }
    uint64_t t = s + 1;
    int uin = vbl + out <= s << 2, win = (t << 2) + out <= vbr;
    if (uin != win) {
        *f = uin ? s : t;
        return;
    }
    int64_t cmp = (int64_t)(vb - ((s + t) << 1)); /* both in R: the nearer, the even one at a tie */
    *f = (cmp < 0 || (cmp == 0 && (s & 1) == 0)) ? s : t;
}

/* x < 10^8 as exactly 8 digits */
static inline void sd_write8(char *p, uint32_t x) {
    uint32_t a = x / 10000, b = x - a * 10000;
    memcpy(p, sd_pairs + 2 * (a / 100), 2);
    memcpy(p + 2, sd_pairs + 2 * (a % 100), 2);
    memcpy(p + 4, sd_pairs + 2 * (b / 100), 2);
    memcpy(p + 6, sd_pairs + 2 * (b % 100), 2);
}

/* repr(value) into text (at least 25 bytes); returns the length (at most 24). */
static int sd_text(double value, char *text) {
    uint64_t bits;
    memcpy(&bits, &value, sizeof bits);
    uint64_t t = bits & (SD_C_MIN - 1);
    int be = (int)((bits >> 52) & 0x7ff);
    char *p = text;
    if (be == 0x7ff) {
        if (t) { /* repr drops the sign of a NaN */
            memcpy(p, "nan", 3);
            return 3;
        }
        if (bits >> 63) *p++ = '-';
        memcpy(p, "inf", 3);
        return (int)(p - text) + 3;
    }
    if (bits >> 63) *p++ = '-';
    uint64_t f;
    int e;
    if (be == 0) {
        if (t == 0) {
            memcpy(p, "0.0", 3);
            return (int)(p - text) + 3;
        }
        sd_decimal(SD_Q_MIN, t, &f, &e);
    } else {
        uint64_t c = t | SD_C_MIN;
        int mq = 1075 - be;
        if (mq > 0 && mq < 53 && ((c >> mq) << mq) == c) { /* an integer below 2^53: its own shortest */
            f = c >> mq;
            e = 0;
        } else {
            sd_decimal(-mq, c, &f, &e);
        }
    }
    /* f's 24 digits with leading zeros, in 32-bit pieces of 8 (f < 2^64); then the zeros at both ends off */
    char digits[24];
    uint64_t top = f / 100000000;
    uint32_t high = (uint32_t)(top / 100000000);
    sd_write8(digits, high);
    sd_write8(digits + 8, (uint32_t)(top - (uint64_t)high * 100000000));
    sd_write8(digits + 16, (uint32_t)(f - top * 100000000));
    int first = 0, end = 24; /* f > 0: both stop at its digits */
    while (digits[first] == '0') first++;
    while (digits[end - 1] == '0') end--;
    const char *d = digits + first;
    int n = end - first;
    int decpt = n + e + 24 - end; /* v = 0.d1d2...dn * 10^decpt */
    if (decpt <= -4 || decpt > 16) { /* d.ddde+XX, at least two exponent digits */
        *p++ = d[0];
        if (n > 1) {
            *p++ = '.';
            memcpy(p, d + 1, (size_t)(n - 1));
            p += n - 1;
        }
        int x = decpt - 1;
        *p++ = 'e';
        *p++ = x < 0 ? '-' : '+';
        if (x < 0) x = -x;
        if (x >= 100) *p++ = (char)('0' + x / 100), x %= 100;
        *p++ = (char)('0' + x / 10);
        *p++ = (char)('0' + x % 10);
    } else if (decpt <= 0) { /* 0.000ddd */
        *p++ = '0', *p++ = '.';
        for (int i = decpt; i < 0; i++) *p++ = '0';
        memcpy(p, d, (size_t)n);
        p += n;
    } else if (decpt < n) { /* ddd.ddd */
        memcpy(p, d, (size_t)decpt);
        p += decpt;
        *p++ = '.';
        memcpy(p, d + decpt, (size_t)(n - decpt));
        p += n - decpt;
    } else { /* ddd000.0 */
        memcpy(p, d, (size_t)n);
        p += n;
        for (int i = n; i < decpt; i++) *p++ = '0';
        *p++ = '.', *p++ = '0';
    }
    return (int)(p - text);
}

#else
#define SHORTEST_DOUBLE_AVAILABLE 0
#endif

#endif
