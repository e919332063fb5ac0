// The names the synthetic scene uses, with their real CLIP text embeddings (a subset of
// OpenGaussian's text_features.json; see third_party_notes.md), compiled into the library.
#pragma once

#include "core/io/text_features.h"

namespace sg::synthetic {

const TextFeatures& ClipVocabulary();

}  // namespace sg::synthetic
