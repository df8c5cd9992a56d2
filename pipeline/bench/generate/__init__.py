"""The task generators: ``diffusion`` the schedule, loss and DDIM sampler as pure functions, ``denoiser`` the MDM-style x0 predictor."""
