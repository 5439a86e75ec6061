#include <stdio.h>
#include <string.h>
#include <time.h>
#include <zip.h>

#include "fmu_tool.h"

/* Every entry gets this modification time, so the same plant gives the same archive. */
enum { fmu_fixed_mtime = 946684800 /* 2000-01-01T00:00:00Z */ };

static int add_buffer(zip_t *zip, const char *name, const fmu_text_t *text, char *err,
                      size_t err_len)
{
    zip_source_t *src = zip_source_buffer(zip, text->data, text->len, 0);
    if (src == NULL) {
        (void)snprintf(err, err_len, "%s: %s", name, zip_strerror(zip));
        return -1;
    }
    const zip_int64_t index = zip_file_add(zip, name, src, ZIP_FL_OVERWRITE | ZIP_FL_ENC_UTF_8);
    if (index < 0) {
        zip_source_free(src);
        (void)snprintf(err, err_len, "%s: %s", name, zip_strerror(zip));
        return -1;
    }
    (void)zip_file_set_mtime(zip, (zip_uint64_t)index, (time_t)fmu_fixed_mtime, 0);
    return 0;
}

static int add_file(zip_t *zip, const char *name, const char *path, char *err, size_t err_len)
{
    FILE *f = fopen(path, "rb");
    if (f == NULL) {
        (void)snprintf(err, err_len, "%s: cannot read (is the build complete? sixpole-fmu "
                       "packs files of the build tree it was built in)", path);
        return -1;
    }
    if (fclose(f) != 0) {
        (void)snprintf(err, err_len, "%s: read error", path);
        return -1;
    }
    zip_source_t *src = zip_source_file(zip, path, 0, -1);
    if (src == NULL) {
        (void)snprintf(err, err_len, "%s: %s", path, zip_strerror(zip));
        return -1;
    }
    const zip_int64_t index = zip_file_add(zip, name, src, ZIP_FL_OVERWRITE | ZIP_FL_ENC_UTF_8);
    if (index < 0) {
        zip_source_free(src);
        (void)snprintf(err, err_len, "%s: %s", name, zip_strerror(zip));
        return -1;
    }
    (void)zip_file_set_mtime(zip, (zip_uint64_t)index, (time_t)fmu_fixed_mtime, 0);
    return 0;
}

int fmu_package(const char *out_path, const fmu_spec_t *spec, const char *binary_path,
                const fmu_payload_file_t *files, size_t n, const fmu_text_t *model,
                const fmu_text_t *build, const fmu_text_t *resource, char *err, size_t err_len)
{
    int zerr = 0;
    zip_t *zip = zip_open(out_path, ZIP_CREATE | ZIP_TRUNCATE, &zerr);
    if (zip == NULL) {
        zip_error_t error;
        zip_error_init_with_code(&error, zerr);
        (void)snprintf(err, err_len, "%s: cannot create: %s", out_path, zip_error_strerror(&error));
        zip_error_fini(&error);
        return -1;
    }
    char name[256];
    /* FMI 2.0 and 3.0 name the platform folder differently. */
    (void)snprintf(name, sizeof name, "binaries/%s/%s.so",
                   spec->fmi == 2 ? "linux64" : "x86_64-linux", spec->id);
    int rc = add_buffer(zip, "modelDescription.xml", model, err, err_len);
    if (rc == 0) {
        rc = add_file(zip, name, binary_path, err, err_len);
    }
    if (rc == 0) {
        rc = add_buffer(zip, "resources/" FMU_PLANT_RESOURCE, resource, err, err_len);
    }
    if (rc == 0 && spec->fmi == 3) {
        rc = add_buffer(zip, "sources/buildDescription.xml", build, err, err_len);
    }
    for (size_t k = 0; rc == 0 && k < n; ++k) {
        if (files[k].fmi == 0 || files[k].fmi == spec->fmi) {
            (void)snprintf(name, sizeof name, "sources/%s", files[k].name);
            rc = add_file(zip, name, files[k].path, err, err_len);
        }
    }
    if (rc != 0) {
        zip_discard(zip);
        return -1;
    }
    if (zip_close(zip) != 0) {
        (void)snprintf(err, err_len, "%s: cannot write: %s", out_path, zip_strerror(zip));
        zip_discard(zip);
        return -1;
    }
    return 0;
}
