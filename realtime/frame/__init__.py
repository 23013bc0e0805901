"""The realtime frame's stages over the splatted gbuffer, one module each: :mod:`.shading` (deferred direct light
with the shared BSDF). Each writes layers under the names of the reference stages that isolate it
(``direct.<light>``), so every approximation is scored alone and in the final image."""
