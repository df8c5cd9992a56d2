"""Text annotations and action labels.

``annotations`` reads human annotation files; ``attach`` decides which texts belong to which
clip (user segments, source texts, synthetic fixture texts, augmented clips inheriting);
``labels`` holds the verb rule; ``offline`` (embeddings + rule)
and ``llm`` (an OpenAI-compatible endpoint through ``chat`` and ``cache``) are the backends,
built from ``schemas.annotate.AnnotateParams`` by ``backends.make_annotator``; ``records`` is what they
return, and ``clip_columns`` turns it into index columns, per-text rows and figures.
"""
