"""The release: merge every source's split shards into InterAct (captured clips) and
InterAct-X (captured + augmented), with a manifest and train-split normalisation statistics."""
