/*
 * sftc_numbers.h: the String list parameters of the native FMUs (P_step_times =
 * "33.0 68.0"), read as sftc_core.stimuli.parse_numbers reads them:
 * text.replace(",", " ").split(), then float() of every item.
 *
 *   split: Python's str.split() separators, i.e. the ASCII whitespace
 *     " \t\n\v\f\r\x1c\x1d\x1e\x1f" and the Unicode spaces U+0085, U+00A0,
 *     U+1680, U+2000-U+200A, U+2028, U+2029, U+202F, U+205F, U+3000 (UTF-8), and ','.
 *   float(): [+|-] (digits [. [digits]] | . digits) [(e|E) [+|-] digits], or
 *     inf / infinity / nan in any case; digits may be grouped by single '_'
 *     between two digits ("1_000.5"). Not accepted, unlike Python: digits of
 *     other scripts than ASCII (U+0660 ...).
 *
 * parse_number_list() allocates the array of values (malloc; NULL for an empty
 * list). The decimal point is '.', whatever the process's locale is.
 */
#ifndef SFTC_NUMBERS_H
#define SFTC_NUMBERS_H

#include <locale.h>
#include <math.h>
#include <stdlib.h>
#include <string.h>

#include "sftc_format.h" /* SFTC_MAYBE_UNUSED */

enum { NUMBERS_OK = 0, NUMBERS_NOT_A_NUMBER = 1, NUMBERS_NOT_FINITE = 2, NUMBERS_NO_MEMORY = 3 };

/* bytes of the separator at s (0 if s does not start with one) */
SFTC_MAYBE_UNUSED static size_t separator_length(const unsigned char *s) {
    if (*s == ',' || *s == ' ' || (*s >= 0x09 && *s <= 0x0d) || (*s >= 0x1c && *s <= 0x1f)) return 1;
    if (s[0] == 0xc2 && (s[1] == 0x85 || s[1] == 0xa0)) return 2;
    if (s[0] == 0xe1 && s[1] == 0x9a && s[2] == 0x80) return 3;
    if (s[0] == 0xe2 && s[1] == 0x80 && ((s[2] >= 0x80 && s[2] <= 0x8a) || s[2] == 0xa8 || s[2] == 0xa9 || s[2] == 0xaf)) return 3;
    if (s[0] == 0xe2 && s[1] == 0x81 && s[2] == 0x9f) return 3;
    if (s[0] == 0xe3 && s[1] == 0x80 && s[2] == 0x80) return 3;
    return 0;
}

SFTC_MAYBE_UNUSED static int same_word(const char *s, size_t n, const char *word) {  /* ASCII case-insensitive equality */
    size_t i;
    if (strlen(word) != n) return 0;
    for (i = 0; i < n; ++i) {
        char a = s[i] >= 'A' && s[i] <= 'Z' ? (char)(s[i] - 'A' + 'a') : s[i];
        if (a != word[i]) return 0;
    }
    return 1;
}

/* digits with single '_' between digits from s[*i]; the digits go to out[*k]; the number of digits read */
SFTC_MAYBE_UNUSED static size_t digit_part(const char *s, size_t n, size_t *i, char *out, size_t *k) {
    size_t count = 0;
    while (*i < n) {
        if (s[*i] >= '0' && s[*i] <= '9') { out[(*k)++] = s[(*i)++]; ++count; }
        else if (s[*i] == '_' && count > 0 && *i + 1 < n && s[*i + 1] >= '0' && s[*i + 1] <= '9') ++*i;
        else break;
    }
    return count;
}

/* Python's float() of the n bytes at s: 1 and *value if valid, 0 otherwise. */
SFTC_MAYBE_UNUSED static int python_float(const char *s, size_t n, double *value) {
    char clean[400];
    size_t i = 0, k = 0, mantissa = 0;
    char *end;
    const char *point = localeconv()->decimal_point;
    int negative = 0;
    if (n == 0 || n >= sizeof clean - 2) return 0;
    if (s[0] == '+' || s[0] == '-') { negative = s[0] == '-'; clean[k++] = s[i++]; }
    if (same_word(s + i, n - i, "inf") || same_word(s + i, n - i, "infinity")) { *value = negative ? -INFINITY : INFINITY; return 1; }
    if (same_word(s + i, n - i, "nan")) { *value = NAN; return 1; }
    mantissa = digit_part(s, n, &i, clean, &k);
    if (i < n && s[i] == '.') {
        clean[k++] = point[0] != '\0' && point[1] == '\0' ? point[0] : '.';
        ++i;
        mantissa += digit_part(s, n, &i, clean, &k);
    }
    if (mantissa == 0) return 0;
    if (i < n && (s[i] == 'e' || s[i] == 'E')) {
        clean[k++] = s[i++];
        if (i < n && (s[i] == '+' || s[i] == '-')) clean[k++] = s[i++];
        if (digit_part(s, n, &i, clean, &k) == 0) return 0;
    }
    if (i != n) return 0;
    clean[k] = '\0';
    *value = strtod(clean, &end);
    return *end == '\0';
}

/*
 * Split text and read every item. On NUMBERS_NOT_A_NUMBER or NUMBERS_NOT_FINITE, *bad is the index of the
 * item and *item, *item_length where it is in text; *values is then NULL.
 */
SFTC_MAYBE_UNUSED static int parse_number_list(const char *text, double **values, size_t *count, size_t *bad, const char **item,
                             size_t *item_length) {
    const unsigned char *s = (const unsigned char *)(text ? text : "");
    size_t n = 0, pass, sep;
    *values = NULL;
    *count = 0;
    for (pass = 0; pass < 2; ++pass) {       /* count the items, then read them */
        const unsigned char *p = s;
        size_t index = 0;
        if (pass == 1 && n > 0 && (*values = (double *)malloc(n * sizeof(double))) == NULL) return NUMBERS_NO_MEMORY;
        while (*p) {
            const unsigned char *start;
            while (*p && (sep = separator_length(p)) > 0) p += sep;
            if (!*p) break;
            start = p;
            while (*p && separator_length(p) == 0) ++p;
            if (pass == 1) {
                double v;
                int ok = python_float((const char *)start, (size_t)(p - start), &v);
                if (!ok || !isfinite(v)) {
                    free(*values);
                    *values = NULL;
                    *bad = index;
                    *item = (const char *)start;
                    *item_length = (size_t)(p - start);
                    return ok ? NUMBERS_NOT_FINITE : NUMBERS_NOT_A_NUMBER;
                }
                (*values)[index] = v;
            }
            ++index;
        }
        n = index;
    }
    *count = n;
    return NUMBERS_OK;
}

#endif /* SFTC_NUMBERS_H */
