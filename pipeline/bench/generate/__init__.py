"""The task generators: ``diffusion`` the schedule, loss and DDIM sampler as pure functions,
``denoiser`` the MDM-style x0 predictor, ``conditioning`` each task's target <h, o, eta> and
condition, ``presets`` the sizes (tiny, paper), ``train`` the training loop (checkpoints,
resume, DDP, DVCLive), ``sample`` the predictions file of a split. Callers import the modules."""
