// Smooth dielectric interface: exact unpolarised Fresnel reflectance, Snell refraction
// and total internal reflection.
#ifndef RADIORAY_MATERIALS_GLSL
#define RADIORAY_MATERIALS_GLSL

// cos_i: cosine between the incident direction (reversed) and the normal on the incident
// side, in [0, 1]; eta = n_incident / n_transmitted. Returns the reflectance and writes
// cos_t (the transmitted cosine); total internal reflection gives 1 and cos_t = 0.
float fresnel_dielectric(float cos_i, float eta, out float cos_t) {
    cos_i = clamp(cos_i, 0.0, 1.0);
    float sin2_t = eta * eta * max(0.0, 1.0 - cos_i * cos_i);
    if (sin2_t >= 1.0) {
        cos_t = 0.0;
        return 1.0;
    }
    cos_t = sqrt(1.0 - sin2_t);
    // r_s and r_p with n_i / n_t = eta: divide both numerators and denominators by n_t.
    float r_s = (eta * cos_i - cos_t) / (eta * cos_i + cos_t);
    float r_p = (cos_i - eta * cos_t) / (cos_i + eta * cos_t);
    return 0.5 * (r_s * r_s + r_p * r_p);
}

// Refracted direction of unit d through a surface with unit normal n facing the incident
// side (dot(d, n) < 0), given eta and cos_t from fresnel_dielectric.
vec3 refract_direction(vec3 d, vec3 n, float eta, float cos_t) {
    float cos_i = -dot(d, n);
    return normalize(eta * d + (eta * cos_i - cos_t) * n);
}

// The smooth dielectric's one random choice, for unit d arriving at unit normal n on the
// incident side: reflect with probability F (the Fresnel reflectance), else refract.
// Choosing by F is what lets the path tracer and the photons carry no weight for it.
// u is uniform in [0, 1); returns true when d was reflected.
bool dielectric_scatter(inout vec3 d, vec3 n, float eta, float u) {
    float cos_t;
    float fresnel = fresnel_dielectric(-dot(d, n), eta, cos_t);
    if (u < fresnel) {
        d = reflect(d, n);
        return true;
    }
    d = refract_direction(d, n, eta, cos_t);
    return false;
}

#endif
