/// File URIs (RFC 8089) as FMI 2.0 gives the resource location, turned into paths.
#ifndef SIXPOLE_FMU_URI_H
#define SIXPOLE_FMU_URI_H

#include <stddef.h>

/// Longest path of the resources folder.
#define FMU_PATH_LEN 1024

/// Writes the local path of file URI uri (file:///p, file:/p or file://localhost/p,
/// percent-escapes decoded; file:///C:/p gives C:/p) to path[len]. Returns 0, or -1 for
/// NULL, another scheme or host, a bad escape or a path longer than len - 1.
int fmu_uri_to_path(const char *uri, char *path, size_t len);

#endif
