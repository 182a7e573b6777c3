"""Render Caustica's demo scene from Python and show it with matplotlib.

    pip install ./python matplotlib
    python examples/python/render_demo.py
"""

import caustica
import matplotlib.pyplot as plt
import numpy as np

scene = caustica.load()  # the built-in Cornell box; or caustica.load("scene.pbrt")
print(scene.info()["description"])


def progress(done, total, photons, seconds):
    print(f"\r{done}/{total} iterations, {photons / max(seconds, 1e-9) / 1e6:.2f} Mphotons/s", end="")


image, stats = caustica.render(scene, iterations=16, photons=200_000, progress=progress, stats=True)
print(f"\n{stats['iterations_completed']} iterations in {stats['times']['total']:.1f} s")

# Display: linear light to sRGB, clipped.
srgb = np.where(image <= 0.0031308, 12.92 * image, 1.055 * np.power(np.maximum(image, 0), 1 / 2.4) - 0.055)
plt.imshow(np.clip(srgb, 0, 1))
plt.axis("off")
plt.title("Caustica: SPPM, 16 iterations")
plt.show()
caustica.write("demo.exr", image)
