/*
 * token.c - the control token's file (token.h).
 */
#include <errno.h>
#include <fcntl.h>
#include <stdint.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <sys/random.h>
#include <sys/stat.h>
#include <unistd.h>

#include "reflecta/error.h"
#include "reflecta/sys/error.h"

#include "token.h"

/* Ours, a directory, and nobody else may write into it. */
static int dir_is_private(const char *path)
{
    struct stat st;
    return lstat(path, &st) == 0 && S_ISDIR(st.st_mode) && st.st_uid == geteuid() &&
           (st.st_mode & 022) == 0;
}

int rf__runtime_dir(char *buf, size_t cap)
{
    const char *xdg = getenv("XDG_RUNTIME_DIR");
    if (xdg && xdg[0] == '/' && strlen(xdg) + 64 < cap && dir_is_private(xdg)) {
        snprintf(buf, cap, "%s", xdg);
        return 0;
    }
    snprintf(buf, cap, "/tmp/reflecta-%ld", (long)geteuid());
    if (mkdir(buf, 0700) < 0 && errno != EEXIST)
        return rf_error_set(RF_EIO, buf, 0, 0, "cannot create: %s", strerror(errno));
    if (!dir_is_private(buf))
        return rf_error_set(RF_EIO, buf, 0, 0,
                            "not a private directory of this user (not used for the token)");
    return 0;
}

int rf__token_path(char *buf, size_t cap, const char *addr_text)
{
    char dir[512];
    int err = rf__runtime_dir(dir, sizeof dir);
    if (err < 0)
        return err;
    /* FNV-1a of the address: one file a server, a fixed-length name. */
    uint64_t h = 1469598103934665603ull;
    for (const char *p = addr_text; *p; p++)
        h = (h ^ (unsigned char)*p) * 1099511628211ull;
    snprintf(buf, cap, "%s/reflecta-%016llx.token", dir, (unsigned long long)h);
    return 0;
}

int rf__token_generate(char *buf, size_t cap)
{
    unsigned char raw[32];
    size_t got = 0;
    if (cap < 2 * sizeof raw + 1)
        return rf_error_set(RF_EINVAL, "token", 0, 0, "buffer too small");
    while (got < sizeof raw) {
        ssize_t n = getrandom(raw + got, sizeof raw - got, 0);
        if (n < 0 && errno == EINTR)
            continue;
        if (n <= 0)
            return rf_error_set(RF_EIO, "token", 0, 0, "getrandom: %s", strerror(errno));
        got += (size_t)n;
    }
    for (size_t i = 0; i < sizeof raw; i++)
        snprintf(buf + 2 * i, 3, "%02x", raw[i]);
    return 0;
}

int rf__token_write(const char *path, const char *token)
{
    char tmp[600];
    int fd = -1;
    for (int tries = 0; tries < 16 && fd < 0; tries++) {
        unsigned r = 0;
        if (getrandom(&r, sizeof r, 0) < 0)
            r = (unsigned)getpid() * 2654435761u + (unsigned)tries;
        snprintf(tmp, sizeof tmp, "%s.%08x", path, r);
        fd = open(tmp, O_WRONLY | O_CREAT | O_EXCL | O_NOFOLLOW | O_CLOEXEC, 0600);
        if (fd < 0 && errno != EEXIST)
            break;
    }
    if (fd < 0)
        return rf_error_set(RF_EIO, path, 0, 0, "cannot create: %s", strerror(errno));
    size_t len = strlen(token);
    int ok = write(fd, token, len) == (ssize_t)len && write(fd, "\n", 1) == 1;
    int why = errno;
    if (close(fd) < 0 && ok) {
        ok = 0;
        why = errno;
    }
    if (!ok || rename(tmp, path) < 0) {
        if (ok)
            why = errno;
        unlink(tmp);
        return rf_error_set(RF_EIO, path, 0, 0, "cannot write the token: %s", strerror(why));
    }
    return 0;
}

int rf__token_find(const char *addr_text, char *buf, size_t cap)
{
    char path[600];
    if (rf__token_path(path, sizeof path, addr_text) < 0) {
        rf_error_clear();
        return 0;
    }
    int fd = open(path, O_RDONLY | O_NOFOLLOW | O_CLOEXEC);
    if (fd < 0)
        return 0;
    struct stat st;
    ssize_t n = -1;
    /* Only a private file of ours is believed. */
    if (fstat(fd, &st) == 0 && S_ISREG(st.st_mode) && st.st_uid == geteuid() &&
        (st.st_mode & 077) == 0)
        n = read(fd, buf, cap - 1);
    close(fd);
    if (n <= 0)
        return 0;
    buf[n] = '\0';
    buf[strcspn(buf, "\r\n")] = '\0';
    return buf[0] != '\0';
}
