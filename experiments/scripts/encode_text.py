#!/usr/bin/env python3
"""Appends CLIP text embeddings to a text_features.json, the file `supergseg query` and `eval` read
texts from (a JSON object: query text -> 512 floats). The encoder is OpenCLIP ViT-B/16 with the
laion2b_s34b_b88k weights, the model LangSplat's image features come from, so the texts match a
scene's language_features/.

  pip install torch open_clip_torch        # once; the weights download on first use
  experiments/scripts/encode_text.py --out SCENE/text_features.json "red mug" "teddy bear"

Entries already in the file are kept, in order; a text already there is encoded again only with
--replace. The file is replaced atomically."""
import argparse
import json
import os
import sys
import tempfile


def encode(texts):
    try:
        import open_clip
        import torch
    except ImportError:
        sys.exit("encode_text.py: needs torch and open_clip_torch (pip install torch open_clip_torch)")
    model, _, _ = open_clip.create_model_and_transforms("ViT-B-16", pretrained="laion2b_s34b_b88k")
    tokenizer = open_clip.get_tokenizer("ViT-B-16")
    with torch.no_grad():
        features = model.eval().encode_text(tokenizer(texts)).float()
    features /= features.norm(dim=-1, keepdim=True)
    return features.tolist()


def main():
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--out", required=True, help="text_features.json to create or extend")
    parser.add_argument("--replace", action="store_true", help="encode texts already present again")
    parser.add_argument("texts", nargs="+", help="query texts")
    args = parser.parse_args()
    features = {}
    if os.path.exists(args.out):
        with open(args.out) as f:
            features = json.load(f)
        if not isinstance(features, dict):
            sys.exit(f"{args.out}: not a text_features.json (expected an object: text -> floats)")
    todo = [t for t in dict.fromkeys(args.texts) if args.replace or t not in features]
    if todo:
        for text, vector in zip(todo, encode(todo)):
            features[text] = vector
    folder = os.path.dirname(os.path.abspath(args.out))
    with tempfile.NamedTemporaryFile("w", dir=folder, delete=False, suffix=".tmp") as f:
        json.dump(features, f)
    os.replace(f.name, args.out)
    print(f"{args.out}: {len(todo)} text(s) encoded, {len(features)} in all")


if __name__ == "__main__":
    main()
