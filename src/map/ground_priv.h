/*
 * ground_priv.h - what ground.c shares with footlock.c (not public).
 */
#ifndef REFLECTA_GROUND_PRIV_H
#define REFLECTA_GROUND_PRIV_H

#include "reflecta/ground.h"

/* Moves the detector onto another floor plane (the live floor while it
 * is refined), keeping each body's samples and contacts. */
void rf__contact_detector_set_plane(rf_contact_detector *cd, const float plane[4]);

#endif
