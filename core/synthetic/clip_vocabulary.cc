#include "core/synthetic/clip_vocabulary.h"

namespace sg::synthetic {

extern const char kClipVocabularyJson[];

const TextFeatures& ClipVocabulary() {
  static const TextFeatures vocabulary =
      ParseTextFeaturesJson(kClipVocabularyJson, "embedded clip_vocabulary.json");
  return vocabulary;
}

}  // namespace sg::synthetic
