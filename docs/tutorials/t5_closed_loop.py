# %% [markdown]
# # t5_closed_loop

# %%
print(1)
