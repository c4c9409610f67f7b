/*
 * names.c - the name lists of names.h, and the SAPI viseme names
 * (rf_viseme_name, speech.h): the live protocol carries viseme ids, so a
 * build without the voice stage names them too.
 */
#include "names.h"

#include "reflecta/speech.h"

const char *const rf__names_arkit52[NAMES_ARKIT52_COUNT] = {
    "eyeBlinkLeft",      "eyeLookDownLeft",    "eyeLookInLeft",
    "eyeLookOutLeft",    "eyeLookUpLeft",      "eyeSquintLeft",
    "eyeWideLeft",       "eyeBlinkRight",      "eyeLookDownRight",
    "eyeLookInRight",    "eyeLookOutRight",    "eyeLookUpRight",
    "eyeSquintRight",    "eyeWideRight",       "jawForward",
    "jawLeft",           "jawRight",           "jawOpen",
    "mouthClose",        "mouthFunnel",        "mouthPucker",
    "mouthLeft",         "mouthRight",         "mouthSmileLeft",
    "mouthSmileRight",   "mouthFrownLeft",     "mouthFrownRight",
    "mouthDimpleLeft",   "mouthDimpleRight",   "mouthStretchLeft",
    "mouthStretchRight", "mouthRollLower",     "mouthRollUpper",
    "mouthShrugLower",   "mouthShrugUpper",    "mouthPressLeft",
    "mouthPressRight",   "mouthLowerDownLeft", "mouthLowerDownRight",
    "mouthUpperUpLeft",  "mouthUpperUpRight",  "browDownLeft",
    "browDownRight",     "browInnerUp",        "browOuterUpLeft",
    "browOuterUpRight",  "cheekPuff",          "cheekSquintLeft",
    "cheekSquintRight",  "noseSneerLeft",      "noseSneerRight",
    "tongueOut"};

const char *const rf__names_vrm[NAMES_VRM_COUNT] = {
    "happy",      "angry",  "sad",      "relaxed",  "surprised", "aa",
    "ih",         "ou",     "ee",       "oh",       "blink",     "blinkLeft",
    "blinkRight", "lookUp", "lookDown", "lookLeft", "lookRight", "neutral"};

static const char *const viseme_names[RF_VISEME_COUNT] = {
    "SILENCE",     "AE_AX_AH", "AA",  "AO",    "EY_EH_UH", "ER",    "Y_IY_IH_IX", "W_UW",
    "OW",          "AW",       "OY",  "AY",    "H",        "R",     "L",          "S_Z",
    "SH_CH_JH_ZH", "TH_DH",    "F_V", "D_T_N", "K_G_NG",   "P_B_M",
};

const char *rf_viseme_name(int id)
{
    return id >= 0 && id < RF_VISEME_COUNT ? viseme_names[id] : "?";
}
