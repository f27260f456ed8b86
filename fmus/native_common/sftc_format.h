/*
 * sftc_format.h: numbers and strings written as Python's repr writes them, so
 * that the native FMUs' error messages read word for word like those of the
 * Python FMUs they reimplement (sftc_core/errors.py formats values with !r).
 *
 *   py_repr(v, out, size)        repr(float): shortest round-trip digits, "0.0038", "1e-09", "118300.0", "inf"
 *   py_repr_str(s, n, out, size) repr(str) of the n bytes at s: 'abc', "it's" (ASCII escapes as Python's)
 *   py_list_repr(v, n, out, size) repr(list of float): "[33.0, 68.0]"
 *
 * C99 and libc only; independent of the locale's decimal point.
 */
#ifndef SFTC_FORMAT_H
#define SFTC_FORMAT_H

#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

/* helpers of the shared headers that not every model calls */
#if defined(__GNUC__) || defined(__clang__)
#define SFTC_MAYBE_UNUSED __attribute__((unused))
#else
#define SFTC_MAYBE_UNUSED
#endif

static void py_repr(double v, char *out, size_t size) {
    char buf[48], digits[24], text[64];
    int prec, exp10 = 0, nd = 0, decpt, i;
    const char *p;
    size_t k = 0;
    if (isnan(v)) { snprintf(out, size, "nan"); return; }
    if (isinf(v)) { snprintf(out, size, v > 0 ? "inf" : "-inf"); return; }
    if (v == 0.0) { snprintf(out, size, signbit(v) ? "-0.0" : "0.0"); return; }
    for (prec = 1; prec <= 17; ++prec) {   /* the fewest significant digits that read back as v */
        snprintf(buf, sizeof buf, "%.*e", prec - 1, v);
        if (strtod(buf, NULL) == v) break;  /* the same locale writes and reads buf */
    }
    for (p = buf; *p && *p != 'e' && *p != 'E'; ++p)
        if (*p >= '0' && *p <= '9' && nd < (int)sizeof digits - 1) digits[nd++] = *p;
    if (*p) exp10 = atoi(p + 1);
    while (nd > 1 && digits[nd - 1] == '0') --nd;
    digits[nd] = '\0';
    decpt = exp10 + 1;                      /* v = 0.digits x 10^decpt */
    if (v < 0) text[k++] = '-';
    if (decpt <= -4 || decpt > 16) {        /* CPython's repr switches to the exponent here */
        text[k++] = digits[0];
        if (nd > 1) { text[k++] = '.'; for (i = 1; i < nd; ++i) text[k++] = digits[i]; }
        snprintf(text + k, sizeof text - k, "e%c%02d", exp10 < 0 ? '-' : '+', exp10 < 0 ? -exp10 : exp10);
    } else {
        if (decpt <= 0) {
            text[k++] = '0'; text[k++] = '.';
            for (i = 0; i < -decpt; ++i) text[k++] = '0';
            for (i = 0; i < nd; ++i) text[k++] = digits[i];
        } else {
            for (i = 0; i < decpt; ++i) text[k++] = i < nd ? digits[i] : '0';
            text[k++] = '.';
            if (decpt >= nd) text[k++] = '0';
            for (i = decpt; i < nd; ++i) text[k++] = digits[i];
        }
        text[k] = '\0';
    }
    snprintf(out, size, "%s", text);
}

SFTC_MAYBE_UNUSED static void py_repr_str(const char *s, size_t n, char *out, size_t size) {
    static const char hex[] = "0123456789abcdef";
    size_t i, k = 0;
    int has_single = memchr(s, '\'', n) != NULL, has_double = memchr(s, '"', n) != NULL;
    char quote = has_single && !has_double ? '"' : '\'';
    if (size < 8) { if (size) out[0] = '\0'; return; }
    out[k++] = quote;
    for (i = 0; i < n && k + 6 < size; ++i) {
        unsigned char ch = (unsigned char)s[i];
        if (ch == (unsigned char)quote || ch == '\\') { out[k++] = '\\'; out[k++] = (char)ch; }
        else if (ch == '\n') { out[k++] = '\\'; out[k++] = 'n'; }
        else if (ch == '\r') { out[k++] = '\\'; out[k++] = 'r'; }
        else if (ch == '\t') { out[k++] = '\\'; out[k++] = 't'; }
        else if (ch < 0x20 || ch == 0x7f) { out[k++] = '\\'; out[k++] = 'x'; out[k++] = hex[ch >> 4]; out[k++] = hex[ch & 15]; }
        else out[k++] = (char)ch;          /* printable ASCII, and UTF-8 bytes of printable characters as Python keeps them */
    }
    out[k++] = quote;
    out[k] = '\0';
}

SFTC_MAYBE_UNUSED static void py_list_repr(const double *v, size_t n, char *out, size_t size) {
    size_t i, k;
    char item[40];
    if (size < 3) { if (size) out[0] = '\0'; return; }
    out[0] = '['; out[1] = '\0';
    for (i = 0; i < n; ++i) {
        py_repr(v[i], item, sizeof item);
        k = strlen(out);
        snprintf(out + k, size - k, "%s%s", i ? ", " : "", item);
    }
    k = strlen(out);
    snprintf(out + k, size - k, "]");
}

#endif /* SFTC_FORMAT_H */
