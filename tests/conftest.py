import os

from hypothesis import HealthCheck, settings

os.environ.setdefault("MPLBACKEND", "Agg")
os.environ.setdefault("JAX_PLATFORMS", "cpu")

# Timing is not what the property tests check: no deadlines, no "too slow" health check (the
# 2-core machines are shared), and in CI a derandomized search so that a run is reproducible.
settings.register_profile("barrierplan", deadline=None, suppress_health_check=[HealthCheck.too_slow])
settings.register_profile("ci", parent=settings.get_profile("barrierplan"), derandomize=True)
settings.load_profile("ci" if os.environ.get("CI") else "barrierplan")
