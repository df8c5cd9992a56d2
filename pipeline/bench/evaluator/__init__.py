"""The contrastive text / interaction evaluator behind the text metrics (TMR-style).

``loss`` the symmetric InfoNCE with near-duplicate texts masked out of the negatives,
``model`` the two encoders, ``features`` the per-frame input of the interaction encoder,
``train`` the training loop and the retrieval scores. Callers import the modules.
"""
