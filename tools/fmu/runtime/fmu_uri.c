#include "fmu_uri.h"

#include <string.h>

static int hex_value(char c)
{
    if (c >= '0' && c <= '9') {
        return c - '0';
    }
    if (c >= 'a' && c <= 'f') {
        return c - 'a' + 10;
    }
    if (c >= 'A' && c <= 'F') {
        return c - 'A' + 10;
    }
    return -1;
}

int fmu_uri_to_path(const char *uri, char *path, size_t len)
{
    static const char scheme[] = "file:";
    static const char localhost[] = "//localhost/";
    if (uri == NULL || path == NULL || len == 0 || strncmp(uri, scheme, sizeof scheme - 1) != 0) {
        return -1;
    }
    const char *p = uri + sizeof scheme - 1;
    if (strncmp(p, localhost, sizeof localhost - 1) == 0) {
        p += sizeof localhost - 2;
    } else if (p[0] == '/' && p[1] == '/') {
        /* An empty authority (file:///p); any other host is not a local file. */
        if (p[2] != '/') {
            return -1;
        }
        p += 2;
    }
    if (p[0] != '/') {
        return -1;
    }
    /* file:///C:/dir names a Windows drive: the path starts at the letter. */
    if (((p[1] >= 'A' && p[1] <= 'Z') || (p[1] >= 'a' && p[1] <= 'z')) && p[2] == ':') {
        ++p;
    }
    size_t out = 0;
    while (*p != '\0') {
        char c = *p++;
        if (c == '%') {
            const int hi = hex_value(p[0]);
            const int lo = hi >= 0 ? hex_value(p[1]) : -1;
            if (lo < 0) {
                return -1;
            }
            c = (char)(hi * 16 + lo);
            p += 2;
        }
        if (out + 1 >= len) {
            return -1;
        }
        path[out++] = c;
    }
    path[out] = '\0';
    return 0;
}
