/*
 * token.h - the server's control token on this machine (token.c): a
 * random token a server without --token makes, kept in a 0600 file of the
 * user's runtime directory, named after the server's address, where the
 * client library of the same user finds it (as Jupyter does).
 */
#ifndef REFLECTA_TOKEN_H
#define REFLECTA_TOKEN_H

#include <stddef.h>

/* The user's runtime directory: $XDG_RUNTIME_DIR when it is a directory of
 * ours that nobody else can write, else /tmp/reflecta-UID (created 0700
 * and checked the same way). 0, or RF_EIO naming what is wrong. */
int rf__runtime_dir(char *buf, size_t cap);
/* The token file of the server at addr_text (rf_addr_format's text). */
int rf__token_path(char *buf, size_t cap, const char *addr_text);
/* A fresh random token, 64 hex digits (cap at least 65). */
int rf__token_generate(char *buf, size_t cap);
/* Writes token to path with mode 0600 (a new file renamed into place,
 * so a stale one of ours is replaced and no link is followed). */
int rf__token_write(const char *path, const char *token);
/* The token of the server at addr_text into buf: 1 found, 0 none. */
int rf__token_find(const char *addr_text, char *buf, size_t cap);

#endif
